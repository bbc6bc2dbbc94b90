"""The token store, both backends: add, lookup, revoke, list; only digests stored; a change
made by another process (the CLI) seen by the service's store without a restart."""

from __future__ import annotations

import json
import multiprocessing
import os
import stat

import pytest

from server.auth.identity import Identity
from server.auth.tokens import FileTokenStore, SqliteTokenStore, TokenError, TokenStore, digest
from server.config import Settings


@pytest.fixture(params=["sqlite", "file"])
def where(request, tmp_path):
    """The settings that pick each backend, on a fresh directory."""
    if request.param == "sqlite":
        return Settings(jobs_db=str(tmp_path / "jobs.sqlite3"))
    return Settings(jobs_db=str(tmp_path / "jobs.sqlite3"), tokens_file=str(tmp_path / "tokens.json"))


def test_open_picks_the_backend_the_settings_name(where):
    store = TokenStore.open(where)
    assert isinstance(store, FileTokenStore if where.tokens_file else SqliteTokenStore)


def test_add_lookup_revoke_list(where):
    store = TokenStore.open(where)
    ada = store.add("ada", "instructor")
    bob = store.add("bob", "student")
    assert ada.startswith("spt_") and len(ada) == 4 + 43 and ada != bob
    assert store.lookup(ada) == Identity("ada", "instructor")
    assert store.lookup(bob) == Identity("bob", "student")
    assert store.lookup(ada[:-1]) is None and store.lookup("") is None and store.lookup("x" * 10_000) is None
    assert [(i.name, i.role, i.revoked) for i in store.list()] == [("ada", "instructor", None), ("bob", "student", None)]

    assert store.revoke("ada") is True
    assert store.lookup(ada) is None, "a revoked token must not be accepted"
    assert store.revoke("ada") is False and store.revoke("nobody") is False
    listed = {i.name: i for i in store.list()}
    assert listed["ada"].revoked is not None and listed["bob"].revoked is None
    # A revoked name may get a new token; the old one stays dead.
    again = store.add("ada", "admin")
    assert store.lookup(again) == Identity("ada", "admin") and store.lookup(ada) is None
    assert len(store.list()) == 3


def test_refusals(where):
    store = TokenStore.open(where)
    store.add("ada", "student")
    with pytest.raises(TokenError, match="already holds"):
        store.add("ada", "admin")
    with pytest.raises(TokenError, match="unknown role"):
        store.add("eve", "root")
    for name in ("", "   ", "a\nb", "x" * 201):
        with pytest.raises(TokenError):
            store.add(name, "student")
    # Owners are names: a token may not take the built-in identities' (their assets and jobs).
    for name in ("local", "anonymous", " anonymous "):
        with pytest.raises(TokenError, match="built-in identity"):
            store.add(name, "student")
    assert [i.name for i in store.list()] == ["ada"]


def test_only_the_digest_is_stored(where, tmp_path):
    store = TokenStore.open(where)
    tokens = [store.add(f"student{i}", "student") for i in range(5)]
    data = b"".join(p.read_bytes() for p in tmp_path.iterdir() if p.is_file())
    for token in tokens:
        assert token.encode() not in data
        assert token[4:].encode() not in data  # nor its random part
        assert digest(token).encode() in data
    if where.tokens_file:  # a fresh file of secrets' digests: the owner's only
        assert stat.S_IMODE(os.stat(where.tokens_file).st_mode) == 0o600


def test_a_change_by_another_store_is_seen_without_reopening(where):
    """The service's store and a CLI's, on the same database or file."""
    service, cli = TokenStore.open(where), TokenStore.open(where)
    assert service.lookup("spt_nothing-yet") is None
    token = cli.add("ada", "student")
    assert service.lookup(token) == Identity("ada", "student")
    cli.revoke("ada")
    assert service.lookup(token) is None
    assert [i.name for i in service.list()] == ["ada"]


def test_a_tokens_file_that_stops_parsing_keeps_the_last_good_tokens(tmp_path):
    path = tmp_path / "tokens.json"
    service = FileTokenStore(path)
    token = FileTokenStore(path).add("ada", "student")
    assert service.lookup(token) is not None
    path.write_text('{"tokens": [')  # a hand edit half done
    assert service.lookup(token) == Identity("ada", "student")
    with pytest.raises(TokenError, match="not a tokens file"):
        FileTokenStore(path)  # but a service does not start on it
    path.write_text(json.dumps({"tokens": [{"name": "eve", "role": "root", "sha256": digest(token), "created": "x"}]}))
    assert service.lookup(token) == Identity("ada", "student")  # an unknown role: not a tokens file either
    path.write_text(json.dumps({"tokens": []}))
    assert service.lookup(token) is None


def _add_many(settings: Settings, prefix: str, n: int) -> None:
    store = TokenStore.open(settings)
    for i in range(n):
        store.add(f"{prefix}{i}", "student")


def test_two_processes_adding_at_once_lose_nothing(where):
    """Writers serialise (the database's lock, the file's lock file): no add is lost.  Spawned,
    not forked: a fork of the xdist worker copies whatever lock one of its threads holds at
    that moment, and a child once waited on it for the whole 60 s (a full-suite run)."""
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_add_many, args=(where, p, 40)) for p in "ab"]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    assert len(TokenStore.open(where).list()) == 80
