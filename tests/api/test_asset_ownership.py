"""Who owns an asset (docs/uploads.md): the app in process with SHADEPLAY_AUTH=required and
tokens for two students, an instructor and an admin.  Each caller lists and reads the
built-ins, its own uploads and the shared ones; another's upload is the unknown id's 404,
and in a scene the unknown id's 422; an upload two people made is both of theirs; its file
goes with its last owner's delete, unless a stored job still names it."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from server.app import create_app
from server.assets.owners import Owners
from server.assets.upload import display_name
from server.config import Settings

ROLES = {"alice": "student", "bob": "student", "ines": "instructor", "root": "admin"}
NOWHERE = "sha256:" + "0" * 64


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """(client, asset directory, token per name): one app for the module; each test uploads
    content of its own (a pixel value of its own), so the tests hold in any order."""
    tmp = tmp_path_factory.mktemp("ownership")
    settings = Settings(auth="required", workers=1, asset_dir=str(tmp / "assets"), jobs_db=str(tmp / "jobs.sqlite3"),
                        max_texture_side=64)
    with TestClient(create_app(settings)) as c:
        tokens = {name: c.app.state.tokens.add(name, role) for name, role in ROLES.items()}
        yield c, tmp / "assets", tokens


def png(value: int) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.full((8, 8, 3), value, np.uint8)).save(buf, "PNG")
    return buf.getvalue()


def as_(tokens, name) -> dict:
    return {"Authorization": f"Bearer {tokens[name]}"}


def upload(c, tokens, name, value, **data):
    return c.post("/v1/assets", files={"file": ("t.png", png(value), "image/png")}, data=data, headers=as_(tokens, name))


def uploaded(c, tokens, name) -> set[str]:
    r = c.get("/v1/assets", headers=as_(tokens, name))
    assert r.status_code == 200
    return set(r.json()["uploaded"])


def files(asset_dir) -> set[str]:
    return {p.name for p in asset_dir.glob("*.npz")}


def same_apart_from_id(a, b, a_id: str, b_id: str) -> None:
    """Two error answers byte-identical but for the id they name and their request ids."""
    assert a.status_code == b.status_code
    scrub = lambda r, i: re.sub(r'"request_id":"[^"]*"', "", r.text.replace(i, "ID"))
    assert scrub(a, a_id) == scrub(b, b_id)


def test_each_caller_lists_the_builtins_its_own_and_the_shared(env):
    c, _, tokens = env
    a = upload(c, tokens, "alice", 11).json()["id"]
    b = upload(c, tokens, "bob", 12).json()["id"]
    shared = upload(c, tokens, "ines", 13, shared="true").json()["id"]
    private = upload(c, tokens, "ines", 14).json()["id"]
    assert {a, shared} <= uploaded(c, tokens, "alice") and not {b, private} & uploaded(c, tokens, "alice")
    assert {b, shared} <= uploaded(c, tokens, "bob") and not {a, private} & uploaded(c, tokens, "bob")
    assert {shared, private} <= uploaded(c, tokens, "ines") and not {a, b} & uploaded(c, tokens, "ines")
    assert {a, b, shared, private} <= uploaded(c, tokens, "root")  # an admin sees every upload
    listing = c.get("/v1/assets", headers=as_(tokens, "bob")).json()
    assert "builtin:checker" in {m["id"] for m in listing["builtin"]}
    assert c.get(f"/v1/assets/{shared}", headers=as_(tokens, "bob")).status_code == 200


def test_a_student_may_not_share(env):
    c, asset_dir, tokens = env
    before = files(asset_dir)
    r = upload(c, tokens, "alice", 21, shared="true")
    assert r.status_code == 403 and r.json()["type"] == "forbidden"
    assert r.headers["WWW-Authenticate"] == 'Bearer realm="shadeplay", error="insufficient_scope"'
    assert files(asset_dir) == before  # refused before anything was stored
    assert upload(c, tokens, "alice", 21, shared="false").status_code == 201


def test_another_students_upload_is_the_unknown_ids_404(env):
    c, _, tokens = env
    a = upload(c, tokens, "alice", 31).json()["id"]
    for method in ("GET", "DELETE"):
        theirs = c.request(method, f"/v1/assets/{a}", headers=as_(tokens, "bob"))
        never = c.request(method, f"/v1/assets/{NOWHERE}", headers=as_(tokens, "bob"))
        assert theirs.status_code == 404, method
        same_apart_from_id(theirs, never, a, NOWHERE)
    assert c.get(f"/v1/assets/{a}", headers=as_(tokens, "alice")).status_code == 200  # still alice's


@pytest.mark.parametrize("route", ["/v1/render", "/v1/shader", "/v1/compare", "/v1/bake"])
def test_a_scene_naming_another_students_upload_is_the_unknown_ids_422(env, route):
    c, _, tokens = env
    a = upload(c, tokens, "alice", 41).json()["id"]

    def body(asset_id):
        scene = {"width": 32, "height": 32, "shading": "phong", "material": {"diffuse_map": asset_id}}
        return {"a": scene, "b": scene} if route == "/v1/compare" else {"scene": scene, "size": 32} if route == "/v1/bake" else scene

    theirs = c.post(route, json=body(a), headers=as_(tokens, "bob"))
    never = c.post(route, json=body(NOWHERE), headers=as_(tokens, "bob"))
    assert theirs.status_code == 422, theirs.text
    same_apart_from_id(theirs, never, a, NOWHERE)
    mine = c.post(route, json=body(a), headers=as_(tokens, "alice"))
    assert mine.status_code in (200, 201), mine.text  # the same scene is its owner's to render


def test_an_async_grade_naming_another_students_upload_is_refused_as_an_unknown_id(env):
    c, _, tokens = env
    a = upload(c, tokens, "alice", 42).json()["id"]

    def grade(asset_id, name):
        return c.post("/v1/grade", headers=as_(tokens, name), json={
            "reference": {"image": asset_id}, "submission": {}, "scenes": [{"width": 8, "height": 8}], "async": True})

    theirs, never = grade(a, "bob"), grade(NOWHERE, "bob")
    assert theirs.status_code == 422 and theirs.json()["loc"] == ["reference", "image"]
    same_apart_from_id(theirs, never, a, NOWHERE)


def test_one_upload_by_two_students_is_both_of_theirs_until_the_last_deletes_it(env):
    c, asset_dir, tokens = env
    first, second = upload(c, tokens, "alice", 51), upload(c, tokens, "bob", 51)
    assert (first.status_code, second.status_code) == (201, 200)  # one content, one id
    asset_id = first.json()["id"]
    assert asset_id in uploaded(c, tokens, "alice") and asset_id in uploaded(c, tokens, "bob")
    assert c.delete(f"/v1/assets/{asset_id}", headers=as_(tokens, "alice")).status_code == 204
    assert asset_id not in uploaded(c, tokens, "alice")
    assert c.get(f"/v1/assets/{asset_id}", headers=as_(tokens, "alice")).status_code == 404
    assert c.get(f"/v1/assets/{asset_id}", headers=as_(tokens, "bob")).status_code == 200  # still bob's
    assert asset_id[7:] + ".npz" in files(asset_dir)
    assert c.delete(f"/v1/assets/{asset_id}", headers=as_(tokens, "bob")).status_code == 204
    assert asset_id[7:] + ".npz" not in files(asset_dir)  # the last owner's delete removes the file
    assert c.get(f"/v1/assets/{asset_id}", headers=as_(tokens, "root")).status_code == 404


def test_only_owners_delete_and_builtins_stay(env):
    c, _, tokens = env
    shared = upload(c, tokens, "ines", 61, shared="true").json()["id"]
    r = c.delete(f"/v1/assets/{shared}", headers=as_(tokens, "alice"))  # she sees it, it is not hers
    assert r.status_code == 403 and r.json()["type"] == "forbidden"
    assert c.delete("/v1/assets/builtin:checker", headers=as_(tokens, "root")).status_code == 404
    assert c.get("/v1/assets/builtin:checker", headers=as_(tokens, "alice")).status_code == 200
    assert c.delete(f"/v1/assets/{shared}", headers=as_(tokens, "ines")).status_code == 204
    assert shared not in uploaded(c, tokens, "alice")  # unshared with its owner's delete


def test_a_bake_is_its_bakers(env):
    c, _, tokens = env
    r = c.post("/v1/bake", json={"scene": {"width": 32, "height": 32, "msaa": 0}, "size": 32},
               headers=as_(tokens, "bob"))
    assert r.status_code in (200, 201), r.text
    asset_id = r.json()["asset"]["id"]
    assert asset_id in uploaded(c, tokens, "bob") and asset_id not in uploaded(c, tokens, "alice")


def test_a_trade_offs_baked_map_is_the_callers(env):
    c, _, tokens = env
    r = c.post("/v1/tradeoff", headers=as_(tokens, "alice"),
               json={"scene": {"width": 32, "height": 32, "material": {"diffuse": [0.3, 0.6, 0.9]}}, "repeats": 1,
                     "knobs": {"bake": [32]}})
    assert r.status_code == 200, r.text
    asset_id = r.json()["points"][0]["scene"]["material"]["diffuse_map"]
    assert asset_id in uploaded(c, tokens, "alice") and asset_id not in uploaded(c, tokens, "bob")


def test_a_stored_job_keeps_a_deleted_asset_for_itself(env):
    c, asset_dir, tokens = env
    a = upload(c, tokens, "alice", 71).json()["id"]
    r = c.post("/v1/grade", headers=as_(tokens, "alice"), json={
        "reference": {"image": a}, "submission": {}, "scenes": [{"width": 8, "height": 8}], "async": True})
    assert r.status_code == 202
    assert c.delete(f"/v1/assets/{a}", headers=as_(tokens, "alice")).status_code == 204
    assert a not in uploaded(c, tokens, "alice")  # no longer hers, nor listed
    assert a[7:] + ".npz" in files(asset_dir)  # but kept: the stored job names it
    assert c.delete(r.json()["url"], headers=as_(tokens, "alice")).status_code == 204  # the job goes
    other = upload(c, tokens, "bob", 72).json()["id"]
    assert c.delete(f"/v1/assets/{other}", headers=as_(tokens, "bob")).status_code == 204
    assert a[7:] + ".npz" not in files(asset_dir)  # no job names it now: collected with the next delete


def test_with_auth_off_the_local_admin_owns_and_deletes(tmp_path):
    with TestClient(create_app(Settings(auth="off", workers=1, asset_dir=str(tmp_path / "assets"),
                                        jobs_db=str(tmp_path / "jobs.sqlite3")))) as c:
        asset_id = c.post("/v1/assets", files={"file": ("t.png", png(81), "image/png")}).json()["id"]
        assert asset_id in c.get("/v1/assets").json()["uploaded"]
        assert c.delete(f"/v1/assets/{asset_id}").status_code == 204
        assert c.get(f"/v1/assets/{asset_id}").status_code == 404
        assert not list((tmp_path / "assets").glob("*.npz"))


def test_an_upload_is_listed_under_each_owners_file_name(env):
    """The name is the caller's: their file name (no folders, no control characters, at most
    120 characters), else the name an instructor shared it under; never another student's."""
    c, _, tokens = env

    def send(who, filename, value, **data):
        return c.post("/v1/assets", files={"file": (filename, png(value), "image/png")}, data=data,
                      headers=as_(tokens, who))

    first = send("alice", "C:\\Users\\alice\\brick wall.png", 201)
    assert first.status_code == 201 and first.json()["name"] == "brick wall.png"
    # (A client percent-encodes control characters in a file name; one that does not has them dropped.)
    assert display_name([("file", ("a/b\x07c\u202e.png\n", b""))]) == "bc.png"
    asset = first.json()["id"]
    again = send("bob", "bob-" + "x" * 200 + ".png", 201)  # the same content, another name
    assert again.json()["id"] == asset and again.json()["name"] == "bob-" + "x" * 116
    meta = lambda who: c.get(f"/v1/assets/{asset}", headers=as_(tokens, who)).json()
    assert meta("alice")["name"] == "brick wall.png" and meta("bob")["name"] == "bob-" + "x" * 116
    # Shared by an instructor: a third student sees the sharer's name, not a student's.
    shared = send("ines", "lecture-3 checker.png", 202, shared="true").json()["id"]
    assert c.get(f"/v1/assets/{shared}", headers=as_(tokens, "bob")).json()["name"] == "lecture-3 checker.png"
    # A map the service made (a bake) has no file name, and the listing's built-ins none either.
    assert "name" not in c.get("/v1/assets/builtin:checker", headers=as_(tokens, "bob")).json()


def test_a_shared_asset_without_a_name_does_not_show_a_students(tmp_path):
    """Shared by an instructor whose row has no name (a name of control characters only):
    another student sees no name rather than the one a student gave it."""
    owners = Owners(tmp_path)
    owners.add("sha256:" + "1" * 64, "alice", name="alice's secret.png")
    owners.add("sha256:" + "1" * 64, "ines", shared=True, name=None)
    assert owners.name_for("sha256:" + "1" * 64, "bob") is None
    assert owners.name_for("sha256:" + "1" * 64, "alice") == "alice's secret.png"
    assert owners.name_for("sha256:" + "1" * 64, None) == "alice's secret.png"  # an admin
