"""Who is asking: each mode of SHADEPLAY_AUTH over the app in process (no render processes:
a route past its identity check answers 503 not_ready where it needs one), the OpenAPI
document's bearer scheme, the access log, and `python -m server token ...` end to end."""

from __future__ import annotations

import csv
import logging
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.auth.cli import roster_names
from server.config import Settings

ROOT = Path(__file__).resolve().parents[2]
OPEN_V1 = {("GET", "/v1/schema"), ("GET", "/v1/materials")}
ADMIN_ONLY = {("GET", "/healthz"), ("GET", "/metrics")}
# Routes whose role or ownership check answers 403 (a student's shared=true; deleting a shared asset).
OWNER_CHECKED = {("POST", "/v1/assets"), ("DELETE", "/v1/assets/{asset_id}")}
CHALLENGE = 'Bearer realm="shadeplay"'
INVALID = CHALLENGE + ', error="invalid_token"'


def _app(tmp_path, auth: str | None, tokens_file: bool = False, host: str = "127.0.0.1"):
    settings = Settings(auth=auth, host=host, workers=1, jobs_db=str(tmp_path / "jobs.sqlite3"),
                        asset_dir=str(tmp_path / "assets"),
                        tokens_file=str(tmp_path / "tokens.json") if tokens_file else None)
    return create_app(settings), settings


@pytest.fixture
def required(tmp_path):
    """An app with SHADEPLAY_AUTH=required, its token store (the jobs database; the file
    store is served in the CLI's tests below), and a token of each role."""
    app, _ = _app(tmp_path, "required")
    store = app.state.tokens
    tokens = {role: store.add(f"{role}-one", role) for role in ("student", "instructor", "admin")}
    return TestClient(app), store, tokens


def bearer(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


def _operations(client):
    """(method, path) of every operation in the document, path parameters filled in."""
    for path, ops in client.get("/openapi.json").json()["paths"].items():
        for method in ops:
            yield method.upper(), path.replace("{asset_id}", "sha256:" + "0" * 64).replace("{job_id}", "0" * 32)


def test_the_default_mode_follows_the_host():
    assert Settings(host="127.0.0.1").auth_mode == Settings(host="::1").auth_mode == "off"
    assert Settings(host="localhost").auth_mode == "off"
    assert Settings(host="0.0.0.0").auth_mode == Settings(host="10.0.0.5").auth_mode == "required"
    assert Settings(host="0.0.0.0", auth="off").auth_mode == "off"
    assert Settings(host="127.0.0.1", auth="optional").auth_mode == "optional"


def test_off_every_caller_is_the_local_admin(tmp_path, caplog):
    app, _ = _app(tmp_path, None)
    assert app.state.tokens is None  # no store opened
    c = TestClient(app)
    caplog.set_level(logging.INFO, logger="shadeplay.access")
    for headers in ({}, bearer("spt_unknown"), {"Authorization": "Basic eDp5"}, {"Authorization": "Bearer"}):
        assert c.get("/v1/assets", headers=headers).status_code == 200
        assert c.get("/metrics", headers=headers).status_code == 200
    assert {r.identity for r in caplog.records if r.name == "shadeplay.access"} == {"local"}


@pytest.mark.parametrize("headers, challenge", [
    ({}, CHALLENGE),
    ({"Authorization": "Bearer"}, INVALID),
    ({"Authorization": "Bearer    "}, INVALID),
    ({"Authorization": "Basic eDp5"}, CHALLENGE),
    ({"Authorization": "spt_abc"}, CHALLENGE),
    ({"Authorization": "Bearer " + "a" * 10_000}, INVALID),
    ({"Authorization": "Bearer two words"}, INVALID),
    ({"Authorization": "Bearer t\u00e9st".encode("latin-1")}, INVALID),
    (bearer("spt_" + "A" * 43), INVALID),
    ([("Authorization", "Bearer spt_a"), ("Authorization", "Bearer spt_b")], CHALLENGE + ', error="invalid_request"'),
], ids=["missing", "bearer-alone", "bearer-spaces", "basic", "no-scheme", "10kB", "two-words", "non-ascii",
        "unknown", "two-headers"])
def test_required_refuses_what_is_not_a_known_token_with_401(required, headers, challenge):
    c, _, _ = required
    for method, path in (("GET", "/v1/assets"), ("POST", "/v1/render")):
        r = c.request(method, path, headers=headers)
        assert r.status_code == 401, (path, r.text)
        assert r.headers["WWW-Authenticate"] == challenge
        body = r.json()
        assert body["type"] == "unauthorized" and body["loc"] == ["header", "Authorization"]
        assert body["request_id"] == r.headers["X-Request-Id"] and body["message"]


def test_required_accepts_a_known_token_and_refuses_it_once_revoked(required):
    c, store, tokens = required
    assert c.get("/v1/assets", headers=bearer(tokens["student"])).status_code == 200
    assert c.get("/v1/assets", headers={"Authorization": "bearer " + tokens["student"]}).status_code == 200
    assert store.revoke("student-one")
    r = c.get("/v1/assets", headers=bearer(tokens["student"]))
    assert r.status_code == 401 and r.headers["WWW-Authenticate"] == INVALID
    assert c.get("/v1/assets", headers=bearer(tokens["instructor"])).status_code == 200


def test_every_v1_route_but_schema_and_materials_needs_an_identity(required):
    c, _, _ = required
    seen = 0
    for method, path in _operations(c):
        if not path.startswith("/v1/"):
            continue
        r = c.request(method, path)
        if (method, path) in OPEN_V1:
            assert r.status_code == 200, (method, path)
        else:
            seen += 1
            assert r.status_code == 401 and r.json()["type"] == "unauthorized", (method, path, r.text)
    assert seen >= 10


def test_healthz_and_metrics_are_for_admins(required):
    c, _, tokens = required
    for path in ("/healthz", "/metrics"):
        assert c.get(path).status_code == 401
        for role in ("student", "instructor"):
            r = c.get(path, headers=bearer(tokens[role]))
            assert r.status_code == 403, (path, role)
            assert r.json()["type"] == "forbidden"
            assert r.headers["WWW-Authenticate"] == CHALLENGE + ', error="insufficient_scope"'
    assert c.get("/metrics", headers=bearer(tokens["admin"])).status_code == 200
    # Past the check, /healthz asks a render process: none runs here.
    assert c.get("/healthz", headers=bearer(tokens["admin"])).json()["type"] == "not_ready"


def test_open_routes_stay_open(required):
    c, _, _ = required
    for path in ("/livez", "/openapi.json", "/docs", "/redoc", "/", "/index.html", "/v1/schema", "/v1/materials"):
        assert c.get(path).status_code == 200, path
    assert c.get("/readyz").json()["type"] == "not_ready"  # its own answer, not a 401


def test_optional_an_absent_token_is_an_anonymous_student(tmp_path, caplog):
    app, _ = _app(tmp_path, "optional")
    c = TestClient(app)
    token = app.state.tokens.add("ada", "admin")
    caplog.set_level(logging.INFO, logger="shadeplay.access")
    assert c.get("/v1/assets").status_code == 200
    assert c.get("/v1/assets", headers=bearer(token)).status_code == 200
    names = [r.identity for r in caplog.records if r.name == "shadeplay.access"]
    assert names == ["anonymous", "ada"]
    # A header that is there must be right, even where none is needed.
    for headers in (bearer("spt_unknown"), {"Authorization": "Bearer"}, {"Authorization": "Basic eDp5"}):
        assert c.get("/v1/assets", headers=headers).status_code == 401
    # Anonymous on an admin route: a token could help, so 401 (not 403).
    r = c.get("/metrics")
    assert r.status_code == 401 and r.headers["WWW-Authenticate"] == CHALLENGE
    assert c.get("/metrics", headers=bearer(token)).status_code == 200


def test_the_access_log_names_the_caller_never_the_token(required, caplog):
    c, _, tokens = required
    caplog.set_level(logging.INFO, logger="shadeplay.access")
    c.get("/v1/assets", headers=bearer(tokens["instructor"]))
    c.get("/v1/assets", headers=bearer(tokens["instructor"] + "x"))
    c.get("/livez")
    access = [r for r in caplog.records if r.name == "shadeplay.access"]
    assert [(r.status, r.identity) for r in access] == [(200, "instructor-one"), (401, None), (200, None)]
    everything = " ".join(str(vars(r)) for r in caplog.records)
    assert tokens["instructor"][4:] not in everything


def test_the_document_declares_the_bearer_scheme_on_protected_operations(required):
    c, _, _ = required
    spec = c.get("/openapi.json").json()
    assert spec["components"]["securitySchemes"]["bearer"]["type"] == "http"
    assert spec["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    assert "security" not in spec  # per operation: the open ones need none
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            key = (method.upper(), path)
            protected = path.startswith("/v1/") and key not in OPEN_V1 or key in ADMIN_ONLY
            assert (op.get("security") == [{"bearer": []}]) == protected, key
            assert ("401" in op["responses"]) == protected, key
            assert ("403" in op["responses"]) == (key in ADMIN_ONLY | OWNER_CHECKED), key
            if protected:
                assert op["responses"]["401"]["content"]["application/json"]["schema"]["$ref"].endswith("/Error")
                assert "WWW-Authenticate" in op["responses"]["401"]["headers"]


# --- the CLI, as a person runs it ----------------------------------------------------

@pytest.fixture(params=["sqlite", "file"])
def cli(request, tmp_path):
    """`python -m server token ...` on a fresh store, an app (required) serving the same
    store, its directory and which backend it is."""
    env = dict(os.environ, SHADEPLAY_JOBS_DB=str(tmp_path / "jobs.sqlite3"), PYTHONPATH=str(ROOT))
    env.pop("SHADEPLAY_TOKENS_FILE", None)
    if request.param == "file":
        env["SHADEPLAY_TOKENS_FILE"] = str(tmp_path / "tokens.json")

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "server", "token", *args], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=60)

    app, _ = _app(tmp_path, "required", tokens_file=request.param == "file")
    return run, TestClient(app), tmp_path, request.param


def test_cli_add_list_revoke_while_the_service_serves(cli):
    run, c, _, kind = cli
    added = run("add", "ada", "--role", "instructor")
    assert added.returncode == 0, added.stderr
    token = added.stdout.strip()
    assert added.stdout == token + "\n" and token.startswith("spt_")  # the token alone on stdout
    assert c.get("/v1/assets", headers=bearer(token)).status_code == 200  # no restart

    refusals = ((("add", "ada", "--role", "admin"), "already holds"), (("add", "bob", "--role", "root"), "invalid choice"),
                (("revoke", "nobody"), "no active token"))
    for args, says in refusals if kind == "sqlite" else refusals[:1]:  # the CLI's own checks: once
        refused = run(*args)
        assert refused.returncode == 2 and says in refused.stderr and refused.stdout == "", args

    listed = run("list")
    assert listed.returncode == 0
    assert listed.stdout.splitlines()[0].split("\t") == ["name", "role", "created", "revoked"]
    assert listed.stdout.splitlines()[1].split("\t")[:2] == ["ada", "instructor"]
    assert token[4:] not in listed.stdout + listed.stderr and "sha256" not in listed.stdout

    assert run("revoke", "ada").returncode == 0
    assert c.get("/v1/assets", headers=bearer(token)).status_code == 401
    assert run("list").stdout.splitlines()[1].split("\t")[3] != "-"


@pytest.mark.parametrize("rows, names", [
    (["email,Name,group", "p1@uni.example,Ada,g1", "p2@uni.example,Bob,g1"], ["Ada", "Bob"]),
    (["\ufeffEmail,group", "p1@uni.example,g1", ",g2", "p2@uni.example,g1"], ["p1@uni.example", "p2@uni.example"]),
    (["student,group", "Ada,g1", "Bob", " Cy ,g2"], ["Ada", "Bob", "Cy"]),
    (["name"], []),
], ids=["name", "email-bom-blank", "first", "header-only"])
def test_a_rosters_names_come_from_name_else_email_else_the_first_column(tmp_path, rows, names):
    (tmp_path / "roster.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    assert roster_names(str(tmp_path / "roster.csv")) == names


def test_cli_import_a_roster(cli):
    run, c, tmp, _ = cli
    (tmp / "roster.csv").write_text("email,name\np1@uni.example,Ada\np2@uni.example,Bob\np3@uni.example,Cy\n")
    assert run("add", "Bob", "--role", "student").returncode == 0  # already holds one: skipped

    done = run("import", "roster.csv", "--out", "tokens.csv")
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and "skipped Bob" in done.stderr
    assert stat.S_IMODE(os.stat(tmp / "tokens.csv").st_mode) == 0o600
    out = list(csv.DictReader((tmp / "tokens.csv").open()))
    assert [(r["name"], r["role"]) for r in out] == [("Ada", "student"), ("Cy", "student")]
    for r in out:
        assert c.get("/v1/assets", headers=bearer(r["token"])).status_code == 200

    again = run("import", "roster.csv", "--out", "tokens.csv", "--role", "instructor")
    assert again.returncode == 2 and "exists" in again.stderr
    assert len(list(csv.DictReader((tmp / "tokens.csv").open()))) == 2  # untouched


def test_with_auth_off_the_document_has_no_bearer_scheme(tmp_path):
    app, _ = _app(tmp_path, "off")
    spec = TestClient(app).get("/openapi.json").json()
    assert "securitySchemes" not in spec["components"]
    for ops in spec["paths"].values():
        for op in ops.values():
            assert "security" not in op and not {"401", "403"} & op["responses"].keys()
