"""The container image, built and run for real: Debian's podman builds docker/Dockerfile on a
Debian 12 base made here by debootstrap (no registry is reachable from this machine), then
runs it as its non-root user with a read-only root filesystem, and it serves a render.

The platform graders run in it too, each in its platform's layout and limits:
- Gradescope's (docker/gradescope/): the zip make_autograder_zip.sh builds, unpacked as
  Gradescope unpacks it in /autograder/source, run_autograder run as root with
  ``--memory 768m --cpus 0.5 --network=none`` (Gradescope's defaults).  The image stands in
  for gradescope/autograder-base after setup.sh (Python 3.11, the GL runtime, the locked
  dependencies in /opt/venv), so only SHADEPLAY_PYTHON points at it; the grader's source is
  the zip's own copy.
- PrairieLearn's (docker/prairielearn/): its image, built on this one, run as the
  grader-host runs it (the job mounted at /grade, owned by root, mode 0700; no network;
  1 GB, 0.9 CPU, 1024 processes: its defaults).

Where this machine cannot run a container at all, the tests skip and print the command
and the error (docs/deploy.md records the outcome on the project's machines).
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import subprocess
import sys
import time
import uuid
import zipfile
from pathlib import Path

import httpx2 as httpx
import jsonschema_rs
import numpy as np
import pytest
from PIL import Image

from server.grader.assignment import load
from tests.live import ROOT, free_port
from tests.robustness.servers import START_S, wait_until

# Every test here uses the image, and the image is built once per test process (the
# module's fixtures): the xdist group keeps the module's tests on one process under
# `make test`'s `-n 2 --dist loadgroup`, so the ~60 s build is paid once, while each check
# still fails on its own, by its own name.
pytestmark = pytest.mark.xdist_group("image")

PODMAN = shutil.which("podman")
DEBOOTSTRAP = shutil.which("debootstrap") or "/usr/sbin/debootstrap"
BASE = "localhost/shadeplay-base:bookworm-minbase"
# One tag per run, removed after it (two runs at once never share or remove each other's).
IMAGE = f"localhost/shadeplay:test-{uuid.uuid4().hex[:8]}"
# Bounds, generous: debootstrap fetches ~200 MB of packages (about a minute here), the build
# installs the GL runtime with apt and the locked wheels with pip (about a minute).
DEBOOTSTRAP_S = 900
BUILD_S = 1200
# What podman needs on this machine kind (../shared/notes/containers.md): crun refuses the
# hybrid cgroups, and the default ulimits cannot be raised here.
CONTAINERS_CONF = """[containers]
default_ulimits = []
[engine]
cgroup_manager = "cgroupfs"
runtime = "runc"
"""


def _run(cmd: list[str], env: dict, timeout: float = 120, check: bool = True, **kw) -> subprocess.CompletedProcess:
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, **kw)
    if check:
        assert out.returncode == 0, f"{' '.join(cmd)} exited {out.returncode}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out


def _cannot(cmd: list[str], out: subprocess.CompletedProcess) -> str:
    last = (out.stderr.strip() or out.stdout.strip() or "(no output)").splitlines()[-1]
    return f"this machine cannot run a container: `{' '.join(cmd)}` exited {out.returncode}: {last}"


@pytest.fixture(scope="module")
def podman(tmp_path_factory):
    if PODMAN is None:
        pytest.skip("podman is not installed (`make test` installs it: scripts/install-system-deps.sh --test)")
    d = tmp_path_factory.mktemp("podman")
    (d / "containers.conf").write_text(CONTAINERS_CONF)
    env = dict(os.environ, CONTAINERS_CONF=str(d / "containers.conf"))
    info = _run([PODMAN, "info"], env, check=False)
    if info.returncode != 0:
        pytest.skip(_cannot([PODMAN, "info"], info))
    # The base image: Debian 12 from Debian's own mirror, as a minimal root filesystem.
    if _run([PODMAN, "image", "exists", BASE], env, check=False).returncode != 0:
        if not Path(DEBOOTSTRAP).exists():
            pytest.skip("debootstrap is not installed (`make test` installs it)")
        rootfs = d / "rootfs"
        _run([DEBOOTSTRAP, "--variant=minbase", "bookworm", str(rootfs), "http://deb.debian.org/debian"], env,
             timeout=DEBOOTSTRAP_S)
        tar = subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE)
        _run([PODMAN, "import", "-", BASE], env, stdin=tar.stdout, timeout=600)
        assert tar.wait(60) == 0
        shutil.rmtree(rootfs, ignore_errors=True)
    smoke = [PODMAN, "run", "--rm", "--network=host", BASE, "true"]
    out = _run(smoke, env, check=False)
    if out.returncode != 0:
        pytest.skip(_cannot(smoke, out))
    return env


@pytest.fixture(scope="module")
def image(podman):
    cmd = [PODMAN, "build", "--pull=never", "--network=host", "--format", "docker", "--build-arg", f"BASE={BASE}",
           "-f", str(ROOT / "docker" / "Dockerfile"), "-t", IMAGE]
    # A TLS proxy's CA for pip (this workplace's package proxy), as the build secret the
    # Dockerfile reads; never a layer of the image.
    if os.environ.get("PIP_CERT") and Path(os.environ["PIP_CERT"]).is_file():
        cmd += ["--secret", f"id=pipca,src={os.environ['PIP_CERT']}"]
    try:
        _run(cmd + [str(ROOT)], podman, timeout=BUILD_S)
        yield IMAGE
    finally:
        _run([PODMAN, "rmi", "-f", IMAGE], podman, check=False)  # the base stays, for the next run


@pytest.fixture(scope="module")
def container(podman, image):
    name = f"shadeplay-test-{uuid.uuid4().hex[:8]}"
    volumes = [f"{name}-data", f"{name}-cache"]
    port = free_port()
    _run([PODMAN, "run", "-d", "--name", name, "--network=host", "--read-only", "--tmpfs", "/tmp",
          "-v", f"{volumes[0]}:/data", "-v", f"{volumes[1]}:/cache",
          "-e", "SHADEPLAY_HOST=127.0.0.1", "-e", f"SHADEPLAY_PORT={port}", "-e", "SHADEPLAY_WORKERS=1", image], podman)
    url = f"http://127.0.0.1:{port}"

    def ready() -> bool:
        state = _run([PODMAN, "inspect", name, "--format", "{{.State.Running}}"], podman, check=False).stdout.strip()
        assert state == "true", _run([PODMAN, "logs", name], podman, check=False).stderr[-3000:]
        try:
            return httpx.get(url + "/readyz", timeout=5).status_code == 200
        except httpx.TransportError:
            return False

    try:
        wait_until(ready, START_S, "the container ready", poll=0.2)
        yield {"name": name, "url": url}
    finally:
        _run([PODMAN, "rm", "-f", name], podman, check=False)
        _run([PODMAN, "volume", "rm", "-f", *volumes], podman, check=False)


def test_the_image_serves_a_render_unprivileged_on_a_read_only_root(podman, image, container):
    """The service, as docs/deploy.md runs it."""
    name, url = container["name"], container["url"]
    # The built-in teapot (data in the package), the shaders, MSAA: a real render.
    r = httpx.post(url + "/v1/render", json={"width": 96, "height": 96, "mesh": {"asset": "builtin:teapot"},
                                               "lighting": "blinn_phong"}, timeout=60)
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    pixels = np.asarray(Image.open(io.BytesIO(r.content)).convert("RGB"), dtype=int)
    assert (np.abs(pixels - pixels[0, 0]).sum(-1) > 30).mean() > 0.1  # a teapot, not an empty frame
    # The playground and the API docs, from static/ with the vendored assets.
    assert "<html" in httpx.get(url + "/", timeout=30).text.lower()
    assert httpx.get(url + "/docs", timeout=30).status_code == 200
    assert httpx.get(url + "/vendor/swagger-ui/swagger-ui-bundle.js", timeout=30).status_code == 200
    # As uid 10001, on a read-only root, running from /app's source (the project not installed).
    assert _run([PODMAN, "exec", name, "id", "-u"], podman).stdout.strip() == "10001"
    inspect = json.loads(_run([PODMAN, "inspect", name], podman).stdout)[0]
    assert inspect["HostConfig"]["ReadonlyRootfs"] is True
    touch = _run([PODMAN, "exec", name, "touch", "/app/x"], podman, check=False)
    assert touch.returncode != 0 and "Read-only file system" in touch.stderr
    where = _run([PODMAN, "exec", name, "/opt/venv/bin/python", "-c",
                  "import importlib.metadata as m, server; print(server.__file__); "
                  "print([d.name for d in m.distributions() if d.name == 'shadeplay'])"], podman).stdout.split()
    assert where == ["/app/server/__init__.py", "[]"]
    # The HEALTHCHECK (Docker format, kept by --format docker) passes: /livez, no render queued.
    assert inspect["Config"]["Healthcheck"]["Test"][-1].count("/livez") == 1
    assert _run([PODMAN, "healthcheck", "run", name], podman, check=False).returncode == 0
    # docs/deploy.md's alternative to a /data volume: podman's --tmpfs with U (owned by the
    # container's user; podman 4.3 ignores mode=1777, and the service then cannot write).
    out = _run([PODMAN, "run", "--rm", "--network=host", "--read-only", "--tmpfs", "/data:rw,U", image,
                "/opt/venv/bin/python", "-c",
                "from server.assets.store import AssetStore; from server.jobs import JobStore; "
                "AssetStore('/data/assets'); JobStore('/data/jobs.sqlite3').close(); print('ok')"], podman)
    assert out.stdout.strip().endswith("ok")


# The platform graders ----------------------------------------------------------------------

EXAMPLE = ROOT / "docs" / "examples" / "blinn_phong_point"
SCHEMAS = ROOT / "tests" / "schemas"
GRADESCOPE_LIMITS = ["--memory", "768m", "--cpus", "0.5"]
GRADESCOPE_MEMORY = 768 * 1024 * 1024
# PrairieLearn's grader-host defaults (apps/grader-host/src/lib/config.ts): 1 GiB, a CPU
# quota of 90 000 µs in 100 000, 1024 processes.
PRAIRIELEARN_LIMITS = ["--memory", "1g", "--cpu-period", "100000", "--cpu-quota", "90000", "--pids-limit", "1024"]
# Bounds on a hang only: one submission takes ~10 s at half a CPU here.
GRADE_S = 300
# The container's own limits as its cgroup states them (v1 here, v2 elsewhere), and its peak
# memory: printed after the grader, read back by _limits.
CGROUP = """
if [ -f /sys/fs/cgroup/cpu.max ]; then
  echo "cgroup cpu $(cat /sys/fs/cgroup/cpu.max)"; echo "cgroup memory $(cat /sys/fs/cgroup/memory.max)"
  echo "cgroup peak $(cat /sys/fs/cgroup/memory.peak 2>/dev/null || echo 0)"
else
  echo "cgroup cpu $(cat /sys/fs/cgroup/cpu/cpu.cfs_quota_us) $(cat /sys/fs/cgroup/cpu/cpu.cfs_period_us)"
  echo "cgroup memory $(cat /sys/fs/cgroup/memory/memory.limit_in_bytes)"
  echo "cgroup peak $(cat /sys/fs/cgroup/memory/memory.max_usage_in_bytes)"
fi
"""


def _validator(name: str):
    return jsonschema_rs.validator_for(json.loads((SCHEMAS / f"{name}_results.schema.json").read_text()))


def _broken_solution() -> tuple[str, int]:
    """The solution with one name misspelt: a compile error, and the line it is on."""
    lines = (EXAMPLE / "solution" / "blinn_phong.frag").read_text().splitlines(keepends=True)
    n = next(i for i, line in enumerate(lines) if "vec3 L = to_light / d;" in line)
    lines[n] = lines[n].replace("to_light / d;", "to_light / distance_to_light;")
    return "".join(lines), n + 1


def _limits(stdout: str) -> dict:
    out = {}
    for line in stdout.splitlines():
        if line.startswith("cgroup "):
            _, key, *values = line.split()
            out[key] = values
    return out


@pytest.fixture(scope="module")
def autograder_source(tmp_path_factory):
    """The zip make_autograder_zip.sh builds, unpacked as Gradescope unpacks it into
    /autograder/source, with setup.sh's bytecode step done here (the image's Python takes
    it when this one is a 3.11 too, as CI's is; otherwise it compiles at start-up)."""
    d = tmp_path_factory.mktemp("gradescope")
    subprocess.run(["bash", str(ROOT / "docker" / "gradescope" / "make_autograder_zip.sh"), str(EXAMPLE),
                    str(d / "autograder.zip")], check=True, capture_output=True, timeout=120)
    with zipfile.ZipFile(d / "autograder.zip") as z:
        z.extractall(d / "source")
    for name in ("run_autograder", "setup.sh"):  # zipfile's extractall keeps no modes
        (d / "source" / name).chmod(0o755)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(d / "source" / "shadeplay" / "server")],
                   check=True, timeout=120)
    return d / "source"


def _gradescope_layout(root: Path, source: Path, frag: str) -> Path:
    """/autograder as Gradescope lays it out for one submission."""
    ag = root / "autograder"
    shutil.copytree(source, ag / "source")
    shutil.copy2(ag / "source" / "run_autograder", ag / "run_autograder")  # Gradescope copies it there
    (ag / "submission").mkdir()
    (ag / "results").mkdir()
    (ag / "submission" / "blinn_phong.frag").write_text(frag)
    return ag


def _run_gradescope(podman: dict, image: str, ag: Path, env: dict | None = None) -> tuple[subprocess.CompletedProcess, float]:
    cmd = [PODMAN, "run", "--rm", *GRADESCOPE_LIMITS, "--network=none", "--no-healthcheck", "--user", "0:0",
           "-v", f"{ag}:/autograder", "-e", "SHADEPLAY_PYTHON=/opt/venv/bin/python"]
    for k, v in (env or {}).items():
        cmd += ["-e", f"{k}={v}"]
    cmd += [image, "sh", "-c", "/autograder/run_autograder; rc=$?; " + CGROUP + "exit $rc"]
    start = time.monotonic()
    out = _run(cmd, podman, timeout=GRADE_S, check=False)
    return out, time.monotonic() - start


def _gradescope_results(ag: Path, out: subprocess.CompletedProcess) -> dict:
    assert out.returncode == 0, f"run_autograder exited {out.returncode}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    results = json.loads((ag / "results" / "results.json").read_text())
    _validator("gradescope").validate(results)
    return results


def test_gradescope_grades_the_solution_inside_its_limits(podman, image, autograder_source, tmp_path, request):
    ag = _gradescope_layout(tmp_path, autograder_source, (EXAMPLE / "solution" / "blinn_phong.frag").read_text())
    out, seconds = _run_gradescope(podman, image, ag)
    results = _gradescope_results(ag, out)
    a = load(EXAMPLE / "assignment.toml")
    assert results["score"] == a.max_points == 10
    assert [(t["name"], t["visibility"]) for t in results["tests"]] == [(s.name, s.visibility) for s in a.scenes]
    assert {"hidden", "after_due_date"} <= {t["visibility"] for t in results["tests"]}
    assert all(t["status"] == "passed" and t["score"] == t["max_score"] for t in results["tests"])
    # Hidden scenes are honoured: the summary a student sees neither names them nor gives the total.
    assert not [s.name for s in a.scenes if s.visibility != "visible" and s.name in results["output"]]
    assert "10 / 10" not in results["output"]
    # The limits were applied, as the container's own cgroup says.
    limits = _limits(out.stdout)
    quota, period = limits["cpu"] if len(limits["cpu"]) == 2 else (None, None)
    assert quota is not None and int(quota) / int(period) == 0.5, limits
    assert int(limits["memory"][0]) == GRADESCOPE_MEMORY, limits
    peak_mb = int(limits["peak"][0]) / 2**20
    # The figure of the Performance section (bench/ has the closing note): the wall
    # time of the whole `podman run`, the container's start-up included.
    # (user_properties: what record_property records, without its warning under xunit2)
    request.node.user_properties += [("gradescope_wall_s", round(seconds, 2)),
                                     ("gradescope_peak_memory_mb", round(peak_mb))]
    print(f"\nGradescope, 6 scenes at 256² inside 768 MB / 0.5 CPU: {seconds:.1f} s wall (podman run, start-up "
          f"included), peak memory {peak_mb:.0f} MB; cgroup cpu {quota}/{period}, memory {limits['memory'][0]}")


def test_gradescope_shows_a_compile_error_as_a_visible_failing_test_with_its_line(podman, image, autograder_source,
                                                                                 tmp_path):
    frag, line = _broken_solution()
    ag = _gradescope_layout(tmp_path, autograder_source, frag)
    out, _ = _run_gradescope(podman, image, ag)
    results = _gradescope_results(ag, out)
    assert results["score"] == 0
    shown = [t for t in results["tests"] if t["visibility"] == "visible" and t["status"] == "failed"
             and f"line {line}" in t["output"] and "distance_to_light" in t["output"]]
    assert shown, results["tests"]


@pytest.mark.parametrize("env", [{"SHADEPLAY_PYTHON": "/bin/false"},
                                 {"SHADEPLAY_ASSIGNMENT": "/autograder/source/assignment/missing.toml"}],
                         ids=["no-interpreter", "no-assignment"])
def test_gradescope_results_are_written_when_the_grader_itself_fails(podman, image, autograder_source, tmp_path, env):
    ag = _gradescope_layout(tmp_path, autograder_source, (EXAMPLE / "solution" / "blinn_phong.frag").read_text())
    (ag / "results" / "results.json").write_text('{"score": 10}')  # a stale file must not stand
    out, _ = _run_gradescope(podman, image, ag, env)
    results = _gradescope_results(ag, out)
    assert results["score"] == 0 and "no valid" in out.stdout
    [test] = results["tests"]
    assert test["visibility"] == "visible" and test["status"] == "failed" and "autograder" in test["output"]


@pytest.fixture(scope="module")
def prairielearn_image(podman, image):
    tag = f"{image}-prairielearn"
    _run([PODMAN, "build", "--pull=never", "--network=none", "--format", "docker", "--build-arg",
          f"SHADEPLAY_IMAGE={image}", "-t", tag, str(ROOT / "docker" / "prairielearn")], podman, timeout=BUILD_S)
    try:
        yield tag
    finally:
        _run([PODMAN, "rmi", "-f", tag], podman, check=False)


def _run_prairielearn(podman: dict, image: str, root: Path, frag: str) -> tuple[dict, int, float]:
    """The job as the grader-host lays it out (its folder root's, 0700), run with its entrypoint."""
    job = root / "job"
    for d in ("student", "tests", "data"):
        (job / d).mkdir(parents=True)
    shutil.copy2(EXAMPLE / "assignment.toml", job / "tests" / "assignment.toml")
    (job / "student" / "blinn_phong.frag").write_text(frag)
    (job / "data" / "data.json").write_text(json.dumps({"params": {}, "correct_answers": {}, "submitted_answers": {}}))
    job.chmod(0o700)
    start = time.monotonic()
    # The grader-host reads results.json only after an exit status of 0: _run checks it.
    _run([PODMAN, "run", "--rm", "--network=none", *PRAIRIELEARN_LIMITS, "-v", f"{job}:/grade",
                "--entrypoint", "/usr/local/bin/shadeplay-grade", image], podman, timeout=GRADE_S)
    seconds = time.monotonic() - start
    path = job / "results" / "results.json"
    results = json.loads(path.read_text())
    _validator("prairielearn").validate(results)
    return results, path.stat().st_size, seconds


def test_prairielearn_grades_in_its_layout_without_network(podman, prairielearn_image, tmp_path, request):
    results, size, seconds = _run_prairielearn(podman, prairielearn_image, tmp_path / "correct",
                                               (EXAMPLE / "solution" / "blinn_phong.frag").read_text())
    a = load(EXAMPLE / "assignment.toml")
    assert results["gradable"] is True and results["score"] == 1.0
    assert size < 1_000_000  # under the grader-host's 1 MB cap
    by_name = {t["name"]: t for t in results["tests"]}
    for s in a.scenes:
        images = by_name[s.name].get("images", [])
        if s.visibility != "visible":
            continue
        assert len(images) == 3, s.name  # yours, expected, difference
        for im in images:
            head, data = im["url"].split(",", 1)
            assert head == "data:image/png;base64"
            assert Image.open(io.BytesIO(base64.b64decode(data))).format == "PNG"
    request.node.user_properties.append(("prairielearn_wall_s", round(seconds, 2)))
    print(f"\nPrairieLearn, 6 scenes at 256² inside 1 GB / 0.9 CPU: {seconds:.1f} s wall, results.json {size} bytes")

    frag, line = _broken_solution()
    results, _, _ = _run_prairielearn(podman, prairielearn_image, tmp_path / "broken", frag)
    assert results["gradable"] is False
    assert any(f"line {line}" in e and "distance_to_light" in e for e in results["format_errors"]), results
