"""Baking (/v1/bake, docs/bake.md): the lighting of a static scene in a map of its UVs.

Measured here (512² map, 256² view, interior pixels, against the float64 reference):
at the bake view RMSE 0.50, max 6 of 255 (the live render: 0.10); with k_s = 0 the same
from views orbited 20° and 90° (RMSE 0.496 and 0.485, max 2 and 3); a baked highlight seen
from 20° away: RMSE 17.9; the light moved 10/20/40/90°: 11.5/23.0/44.1/72.1 (k_s = 0).
All deterministic on llvmpipe.  The bounds sit a level (max) and ~20 % (RMSE) over the
measured values: the error is the map's texels, bilinearly filtered (RMSE 0.5 against the
live render's 0.10), and a driver's filter may round a blend the other way.  They were
RMSE 1.0 with max 10 and 5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.errors import ShadeplayError
from server.gpu.bake import bake, bake_key, fill_gutter
from server.render.tradeoff import keep_baked
from server.reference import reference_image
from server.scene.baked import baked_scene
from server.scene.parse import parse_scene
from tests.support import interior

MAP = 512
VIEW = {"width": 256, "height": 256}
DIFFUSE_ONLY = {"material": {"specular": [0, 0, 0]}}


def _orbit(deg: float) -> dict:
    t = math.radians(deg)
    return {"camera": {"eye": [3 * math.sin(t), 0.0, 3 * math.cos(t)]}}


def _light_turned(scene_json: dict, deg: float) -> dict:
    x, y, z = parse_scene(scene_json).lights[0].position
    t = math.radians(deg)
    return {"lights": [{"type": "point", "position": [x * math.cos(t) + z * math.sin(t), y, -x * math.sin(t) + z * math.cos(t)]}]}


def _errors(renderer, assets, baked_from: dict, seen: dict) -> tuple[float, float]:
    """RMSE and max (1/255) of the baked map shown in scene ``seen``, vs its reference."""
    source = parse_scene(baked_from, assets=assets)
    asset_id = keep_baked(renderer, bake(renderer, source, MAP).pixels)
    view = parse_scene(seen, assets=assets)
    shown = renderer.render(parse_scene(baked_scene(view, asset_id), assets=assets)).pixels.astype(float)
    ref = reference_image(view)
    mask = interior(ref.mask, renderer.render(view).coverage)
    d = (shown - ref.quantized().astype(float))[mask]
    return float(np.sqrt(np.mean(d * d))), float(np.abs(d).max())


def test_at_the_bake_view_the_map_is_the_lighting(renderer, assets):
    rmse, worst = _errors(renderer, assets, VIEW, VIEW)
    assert rmse <= 0.6 and worst <= 7, (rmse, worst)  # measured 0.501, 6: the highlight's texels


@pytest.mark.parametrize("deg", [20, 90])
def test_view_independent_light_holds_from_any_view(renderer, assets, deg):
    scene = VIEW | DIFFUSE_ONLY
    rmse, worst = _errors(renderer, assets, scene, scene | _orbit(deg))
    assert rmse <= 0.6 and worst <= 4, (rmse, worst)  # measured 0.496 / 2 at 20°, 0.485 / 3 at 90°


def test_a_baked_highlight_stays_where_the_bake_eye_saw_it(renderer, assets):
    rmse, _ = _errors(renderer, assets, VIEW, VIEW | _orbit(20))
    assert rmse >= 10


def test_error_grows_as_the_light_moves(renderer, assets):
    scene = VIEW | DIFFUSE_ONLY
    rmses = [_errors(renderer, assets, scene, scene | _light_turned(scene, deg))[0] for deg in (10, 20, 40)]
    assert rmses[0] >= 5
    assert rmses[0] < rmses[1] < rmses[2]


def test_the_sphere_seam_wraps(renderer, assets):
    """The icosphere's seam triangles reach u = 1.09: drawn again one tile left, they fill
    the map's left edge, so nearly all of it is surface and both edges agree."""
    result = bake(renderer, parse_scene(VIEW | DIFFUSE_ONLY), 256)
    assert result.coverage >= 0.98
    assert abs(result.uv_area - result.coverage) < 0.01
    left, right = result.pixels[16:-16, 0].astype(int), result.pixels[16:-16, -1].astype(int)
    # Measured max 2, mean 0.17: the two columns are a texel apart on the sphere (u = 0.5/256
    # and 1 − 0.5/256, 1.4° of longitude), across which this light changes by up to 2
    # levels.  Bound one level over that; it was 6.
    assert np.abs(left - right).max() <= 3, np.abs(left - right).max()


def test_baking_runs_per_fragment_whatever_the_shading(renderer, assets):
    a = bake(renderer, parse_scene(VIEW | {"shading": "gouraud"}), 128).pixels
    b = bake(renderer, parse_scene(VIEW | {"shading": "phong"}), 128).pixels
    assert np.array_equal(a, b)
    assert bake_key(parse_scene({"shading": "flat"})).shading == "phong"


def test_gutter_takes_the_nearest_covered_texel_across_edges_too():
    rgb = np.zeros((8, 8, 3), np.uint8)
    covered = np.zeros((8, 8), bool)
    rgb[0, 0], covered[0, 0] = 90, True
    rgb[4, 4], covered[4, 4] = 30, True
    out = fill_gutter(rgb, covered)
    assert out[1, 1, 0] == 90 and out[2, 1, 0] == 90
    assert out[7, 7, 0] == 90  # one texel from (0, 0) across the corner, three from (4, 4)
    assert out[3, 3, 0] == 30 and out[4, 6, 0] == 30
    assert np.array_equal(out[covered], rgb[covered])
    assert set(np.unique(out)) == {30, 90}


@pytest.mark.parametrize("fields,loc,text", [
    ({"mesh": {"primitive": "cube"}}, ["scene", "mesh"], "overlap"),
    ({"lighting": "unlit"}, ["scene", "lighting"], "no light"),
    ({"shader": {"fragment": "out vec4 c; void main() { c = vec4(1); }"}}, ["scene", "shader"], "built-in"),
])
def test_what_cannot_be_baked_is_refused(renderer, fields, loc, text):
    with pytest.raises(ShadeplayError) as info:
        bake(renderer, parse_scene(fields), 64)
    assert info.value.loc == loc and text in info.value.message


@pytest.mark.parametrize("uvs,text", [(None, "no UV"), ("zero", "no texel"), ("huge", "tiles")])
def test_meshes_whose_uvs_cannot_hold_a_map_are_refused(renderer, assets, uvs, text):
    from server.geometry.primitives import icosphere

    mesh = icosphere(1)
    arrays = {"positions": mesh.positions.astype("f4"), "normals": mesh.normals.astype("f4"), "indices": mesh.indices}
    if uvs == "zero":
        arrays["uvs"] = np.zeros((len(mesh.positions), 2), "f4")  # every vertex at one UV point
    elif uvs == "huge":
        arrays["uvs"] = np.random.default_rng(0).uniform(-100, 100, (len(mesh.positions), 2)).astype("f4")
    asset_id, _ = assets.store.put("mesh", arrays, {"faces": mesh.face_count})
    with pytest.raises(ShadeplayError, match=text) as info:
        bake(renderer, parse_scene({"mesh": {"asset": asset_id}}, assets=assets), 64)
    assert info.value.loc == ["scene", "mesh"]


def test_the_baked_scene_is_unlit_and_draws_no_light(renderer, assets):
    scene = parse_scene(VIEW | {"shading": "gouraud", "lighting": "cel", "cel": {"outline": {}},
                                "environment": {"cubemap": "builtin:sky", "reflect": {"strength": 0.4}}}, assets=assets)
    shown = parse_scene(baked_scene(scene, "builtin:checker"), assets=assets)
    assert (shown.lighting, shown.shading, shown.lights, shown.cel) == ("unlit", "phong", [], None)
    assert shown.environment.reflect is None and shown.environment.skybox
    assert shown.material.diffuse_map == "builtin:checker" and shown.material.diffuse == (1.0, 1.0, 1.0)
