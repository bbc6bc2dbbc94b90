"""The lock files: every package pinned with its hashes, every range of pyproject.toml met by
the pinned version and capped at the next major, the image's lock a part of the test lock
(one set of tested versions), and the running environment exactly the test lock (what
`make` installs with --require-hashes)."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def lock(name: str) -> dict[str, tuple[str, list[str]]]:
    """{package: (version, [sha256, ...])} of requirements/NAME.txt."""
    text = (ROOT / "requirements" / name).read_text()
    out = {}
    for block in re.split(r"\n(?=[A-Za-z0-9])", text):
        m = re.match(r"([A-Za-z0-9._-]+)==(\S+)", block)
        if m:
            out[canonicalize_name(m.group(1))] = (m.group(2), re.findall(r"--hash=sha256:([0-9a-f]{64})", block))
    return out


RUNTIME, TEST, BENCH = lock("runtime.txt"), lock("test.txt"), lock("bench.txt")


@pytest.mark.parametrize("name", ["runtime.txt", "test.txt", "bench.txt"])
def test_every_package_is_pinned_with_hashes(name):
    text = (ROOT / "requirements" / name).read_text()
    entries = [line for line in text.splitlines() if re.match(r"[A-Za-z0-9]", line)]
    assert entries and all("==" in e for e in entries), [e for e in entries if "==" not in e]
    assert all(hashes for _, hashes in lock(name).values())
    assert "scripts/lock.sh" in text  # how to refresh it is in the file


def test_runtime_lock_is_the_test_locks_versions():
    assert {n: v for n, (v, _) in RUNTIME.items()} == {n: TEST[n][0] for n in RUNTIME}


def test_bench_lock_is_the_test_lock_and_the_bench_extra():
    """make bench installs requirements/bench.txt into the test venv: every tested version is
    kept, and what it adds is the bench extra and what that needs."""
    assert {n: TEST[n] for n in TEST} == {n: BENCH[n] for n in TEST}
    extra = {canonicalize_name(Requirement(s).name) for s in PROJECT["optional-dependencies"]["bench"]}
    assert extra <= set(BENCH) - set(TEST)


@pytest.mark.parametrize("spec", PROJECT["dependencies"] + PROJECT["optional-dependencies"]["test"] + PROJECT["optional-dependencies"]["bench"])
def test_each_range_is_met_by_the_lock_and_capped(spec):
    req = Requirement(spec)
    name = canonicalize_name(req.name)
    runtime = spec in PROJECT["dependencies"]
    locked = BENCH if spec in PROJECT["optional-dependencies"]["bench"] else TEST
    assert name in locked and (not runtime or name in RUNTIME), f"{req.name} is not locked: run scripts/lock.sh"
    assert Version(locked[name][0]) in req.specifier, f"{req.name}=={locked[name][0]} is outside {req.specifier}"
    uppers = [s for s in req.specifier if s.operator == "<"]
    assert uppers, f"{req.name}: no cap on an untested major"
    floor = min(Version(s.version) for s in req.specifier if s.operator == ">=")
    assert floor.release[:2] == Version(locked[name][0]).release[:2] or floor == Version(locked[name][0]), (
        f"{req.name}: the floor {floor} is not the tested {locked[name][0]}")


def test_the_environment_is_the_test_lock():
    installed = {canonicalize_name(d.metadata["Name"]): d.version for d in metadata.distributions()}
    wrong = {n: (v, installed.get(n)) for n, (v, _) in TEST.items() if installed.get(n) != v}
    assert not wrong, f"not as locked (make test installs the lock): {wrong}"


def test_known_vulnerable_floors_are_past():
    assert Version(TEST["python-multipart"][0]) >= Version("0.0.18")  # CVE-2024-53981
    assert Version(TEST["starlette"][0]) >= Version("0.49.1")  # CVE-2024-47874, CVE-2025-54121, CVE-2025-62727
    assert Version(TEST["pillow"][0]) >= Version("10.3")  # CVE-2024-28219
