"""The playground's Lecture menu (static/lecture.json): every entry's scenes, rendered by the
service, show what the entry's text says.  The expectations come from closed forms on the
exact sphere and plane (ray casts here, in float64) or from the float64 reference
(server/reference/), never from the renderer; the tolerances are the measured values with a
little room, stated at each assertion."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from server.assets import builtin
from server.encode import decode_png
from server.reference import reference_image
from server.reference.camera import primary_rays
from server.scene.parse import parse_scene
from tests.support import erode

LECTURE = json.loads((Path(__file__).resolve().parents[2] / "static" / "lecture.json").read_text())
ENTRIES = {e["id"]: e for e in LECTURE["entries"]}
# The lecture's techniques (issue 30, item 7), each an entry.
TECHNIQUES = ["shading", "highlights", "attenuation", "spot", "maps", "cel", "environment", "bake", "energy"]


def variant(entry: str, label: str) -> dict:
    return next(v["scene"] for v in ENTRIES[entry]["variants"] if v["label"] == label)


_cache: dict[str, np.ndarray] = {}


def render(client, scene: dict) -> np.ndarray:
    """The service's image of the scene as the page sends it (float, 0–255)."""
    key = json.dumps(scene, sort_keys=True)
    if key not in _cache:
        r = client.post("/v1/render", json=scene)
        assert r.status_code == 200, r.text
        _cache[key] = decode_png(r.content).astype(np.float64)
    return _cache[key]


def rays(scene: dict):
    s = parse_scene(scene)
    return s, *primary_rays(s.camera, s.width, s.height)


def sphere_hits(scene: dict):
    """The unit sphere at the origin, hit exactly: mask, points, normals and unit V per pixel."""
    s, o, d = rays(scene)
    b = d @ o
    disc = b * b - (o @ o - 1.0)
    mask = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0))
    p = o + t[..., None] * d
    return s, mask, p, p.copy(), -d


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def numbers(text: str) -> set[str]:
    return set(re.findall(r"\d+\.\d+", text))


def test_every_technique_has_an_entry_with_two_or_three_sentences_and_valid_scenes(client):
    assert [e["id"] for e in LECTURE["entries"]] == TECHNIQUES
    builtins = {a["id"] for a in client.get("/v1/assets").json()["builtin"]}
    for e in LECTURE["entries"]:
        sentences = [s for s in re.split(r"(?<=[.!?])\s+(?=[A-Z“(])", e["text"].strip()) if s]
        assert 2 <= len(sentences) <= 3, (e["id"], sentences)
        assert e["title"] and e["variants"]
        for v in e["variants"]:
            # Only built-in assets: every entry works on a fresh service.
            used = set(re.findall(r'"(builtin:[\w-]+)"', json.dumps(v["scene"])))
            assert used <= builtins, used - builtins
            assert "sha256:" not in json.dumps(v["scene"])
            render(client, v["scene"])


# ---- flat, Gouraud, Phong --------------------------------------------------------------


def single_colour_neighbourhoods(img, mask) -> float:
    """The fraction of the masked pixels whose 3×3 neighbourhood is all one colour."""
    p = np.pad(img, ((1, 1), (1, 1), (0, 0)), mode="edge")
    same = np.ones(mask.shape, bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            same &= (p[dy : dy + mask.shape[0], dx : dx + mask.shape[1]] == img).all(-1)
    return float(same[mask].mean())


def test_flat_is_one_colour_per_triangle_gouraud_and_phong_match_the_reference(client):
    scenes = {k: variant("shading", k) for k in ("flat", "Gouraud", "Phong")}
    assert len({json.dumps({**s, "shading": None}, sort_keys=True) for s in scenes.values()}) == 1  # only shading differs
    flat, phong, gouraud = (render(client, scenes[k]) for k in ("flat", "Phong", "Gouraud"))
    _, mask, *_ = sphere_hits(scenes["flat"])
    inner = erode(mask, 3)
    # Piecewise constant: all but the pixels along the facets' edges sit in a one-colour 3×3
    # (measured 0.83 flat; 0.07 Phong, 0.03 Gouraud, whose colours change every pixel or two).
    shares = {k: single_colour_neighbourhoods(img, inner) for k, img in (("flat", flat), ("Phong", phong), ("Gouraud", gouraud))}
    print("one-colour 3x3 shares", shares)
    assert shares["flat"] > 0.7 and shares["Phong"] < 0.2 and shares["Gouraud"] < 0.3, shares

    row = flat.shape[0] // 2
    across = inner[row]

    def scanline(img):
        line = img[row, across]
        jumps = int((np.abs(np.diff(line, axis=0)).max(-1) > 8).sum())
        return len({tuple(c) for c in line}), jumps

    # The middle row crosses ~16 facets: flat is a staircase of a few colours with a jump at
    # each edge, Phong a gradient (measured 23 colours and 11 jumps; 274 colours, no jump).
    (colours_flat, jumps_flat), (colours_phong, jumps_phong) = scanline(flat), scanline(phong)
    print("scanline: flat", colours_flat, jumps_flat, "phong", colours_phong, jumps_phong, "peaks", phong[..., 1].max(), gouraud[..., 1].max())
    assert colours_flat <= 40 and jumps_flat >= 8, (colours_flat, jumps_flat)
    assert colours_phong >= 150 and jumps_phong == 0, (colours_phong, jumps_phong)
    # The text: Gouraud's highlight is dimmer than Phong's, blended from vertices that miss it
    # (measured peaks 225 and 175 in green).
    assert phong[..., 1].max() - gouraud[..., 1].max() >= 20, (phong[..., 1].max(), gouraud[..., 1].max())

    # Each against the float64 reference on the same triangles: flat lit once per triangle at
    # its centre, Gouraud per vertex, Phong per pixel.  At 128² (the same scene, smaller; the
    # reference ray-casts every triangle for every pixel): measured max 0, 1, 1 and RMS 0, 0.10, 0.05.
    for name, s in scenes.items():
        small = {**s, "width": 128, "height": 128}
        got = render(client, small)
        ref = reference_image(small, geometry="mesh")
        m = erode(ref.mask, 2)
        if name == "flat":
            f = np.pad(ref.face, 1, constant_values=-2)
            for dy in (0, 1, 2):  # away from the facets' edges, which MSAA blends
                for dx in (0, 1, 2):
                    m &= f[dy : dy + 128, dx : dx + 128] == ref.face
        d = np.abs(got[m] - ref.quantized()[m])
        print(name, "vs reference: max", d.max(), "rms", math.sqrt(np.mean(d * d)))
        assert d.max() <= 2 and math.sqrt(np.mean(d * d)) < 0.3, (name, d.max())


# ---- Phong and Blinn-Phong ---------------------------------------------------------------


def highlight_area(scene: dict, lobe) -> int:
    """Pixels where k_s·spec exceeds half of k_s, from the closed form on the exact sphere."""
    s, mask, p, n, v = sphere_hits(scene)
    light = np.asarray(scene["lights"][0]["position"], float)
    l = unit(light - p)
    return int((mask & (lobe(n, l, v) ** scene["material"]["shininess"] > 0.5)).sum())


def test_blinn_phong_highlight_is_about_four_times_phongs_at_the_same_n(client):
    phong_s, blinn_s = variant("highlights", "Phong"), variant("highlights", "Blinn-Phong")
    assert phong_s["material"] == blinn_s["material"] and phong_s["lighting"] == "phong" and blinn_s["lighting"] == "blinn_phong"
    ks = phong_s["material"]["specular"][1] * 255
    assert phong_s["material"]["diffuse"][1] == 0  # green is the highlight alone
    got = {k: int((render(client, s)[..., 1] > 0.5 * ks).sum()) for k, s in (("phong", phong_s), ("blinn", blinn_s))}

    def r_dot_v(n, l, v):
        r = 2 * np.sum(n * l, -1, keepdims=True) * n - l
        return np.maximum(np.sum(r * v, -1), 0)

    def n_dot_h(n, l, v):
        return np.maximum(np.sum(n * unit(l + v), -1), 0)

    want = {"phong": highlight_area(phong_s, r_dot_v), "blinn": highlight_area(blinn_s, n_dot_h)}
    # The closed form on the exact sphere: 2284 and 8992 pixels; the service's icosphere
    # measured 2260 and 8920 (within 1.1 %), a ratio of 3.95.
    for k in got:
        assert abs(got[k] - want[k]) <= 0.03 * want[k], (k, got[k], want[k])
    ratio = got["blinn"] / got["phong"]
    print("highlight areas", got, want, ratio)
    assert 3.5 <= ratio <= 4.5, ratio  # the text's "about four times"
    assert "four times" in ENTRIES["highlights"]["text"]
    assert f"n = {phong_s['material']['shininess']:g}" in ENTRIES["highlights"]["text"]


# ---- attenuation -----------------------------------------------------------------------


def test_attenuation_scales_the_centre_by_the_closed_form_at_the_lights_distance(client):
    base_s = variant("attenuation", "(1, 0, 0)")
    s, mask, p, n, v = sphere_hits(base_s)
    h, w = mask.shape
    cy, cx = h // 2, w // 2
    light = np.asarray(base_s["lights"][0]["position"], float)
    d = np.linalg.norm(light - p[cy, cx])
    base = render(client, base_s)
    far = np.linalg.norm(light - p, axis=-1)
    lit = erode(mask, 3) & (base[..., 0] > 60) & (base.max(-1) < 250)  # lit, and not clamped
    text_numbers = numbers(ENTRIES["attenuation"]["text"])
    assert f"{d:.2f}" in text_numbers, (d, text_numbers)  # the distance the text gives
    images = {}
    for label in ("c2 = 0.3", "c3 = 0.1"):
        sc = variant("attenuation", label)
        a = sc["lights"][0]["attenuation"]
        assert sc["material"] == base_s["material"] and sc["lights"][0]["position"] == base_s["lights"][0]["position"]

        def f_a(dist):
            return np.minimum(1 / (a["constant"] + a["linear"] * dist + a["quadratic"] * dist * dist), 1)

        got = render(client, sc)
        # Both 8-bit roundings: within 1.5 levels of f_a(d) × the unattenuated centre (measured 0.32).
        assert np.abs(got[cy, cx] - f_a(d) * base[cy, cx]).max() <= 1.5, (label, got[cy, cx], f_a(d) * base[cy, cx])
        assert f"{f_a(d):.2f}" in text_numbers, (label, f_a(d), text_numbers)
        # And every lit pixel by f_a at its own distance (measured max 1.0): so c3, equal to c2 near
        # the centre, dims the far side more (the text's "falls off faster"); measured max 0.79.
        diff = np.abs(got[lit] - f_a(far[lit])[:, None] * base[lit])
        print(label, "centre", np.abs(got[cy, cx] - f_a(d) * base[cy, cx]).max(), "every pixel", diff.max())
        assert diff.max() <= 1.5, (label, diff.max())
        images[label] = got
    # The text: c3 is brighter than c2 on the near side and darker on the far side.  The closed
    # form's f3/f2 = (1 + 0.3·d)/(1 + 0.1·d²) over the nearest and farthest tenth of the lit
    # pixels: measured within 0.0002 of it on each side (1.047 and 0.967).
    ratio = images["c3 = 0.1"][..., 0] / np.maximum(images["c2 = 0.3"][..., 0], 1)
    closed = (1 + 0.3 * far) / (1 + 0.1 * far * far)
    near_side, far_side = lit & (far < np.quantile(far[lit], 0.1)), lit & (far > np.quantile(far[lit], 0.9))
    print("f3/f2 near", ratio[near_side].mean(), closed[near_side].mean(), "far", ratio[far_side].mean(), closed[far_side].mean())
    for side in (near_side, far_side):
        assert abs(ratio[side].mean() - closed[side].mean()) < 0.005, (ratio[side].mean(), closed[side].mean())
    assert ratio[near_side].mean() > 1 > ratio[far_side].mean()


# ---- spot ------------------------------------------------------------------------------


def test_spot_outside_the_cone_is_ambient_only_and_the_exponent_is_cos_to_the_n(client):
    hard_s, soft_s = variant("spot", "exponent 0"), variant("spot", "exponent 100")
    s, mask, p, n, v = sphere_hits(hard_s)
    spot = hard_s["lights"][0]
    cutoff = spot["cutoff_deg"]
    axis = unit(np.asarray(spot["direction"], float))
    to_p = unit(p - np.asarray(spot["position"], float))
    cos_angle = np.clip(to_p @ axis, -1, 1)
    angle = np.degrees(np.arccos(cos_angle))
    ambient = np.round(255 * np.asarray(hard_s["material"]["ambient"]) * np.asarray(spot["ambient"]))
    inner = erode(mask, 3)
    outside, inside = inner & (angle > cutoff + 0.5), inner & (angle < cutoff - 0.5)
    assert outside.sum() > 10000 and inside.sum() > 10000  # the cone's edge crosses the sphere
    for sc in (hard_s, soft_s):
        img = render(client, sc)
        assert np.abs(img[outside] - ambient).max() <= 0.5  # measured exactly k_a·I_a
        assert (img[inside].sum(-1) > ambient.sum() + 3).mean() > 0.95  # lit inside the cone (its N·L > 0 part)
    # f_spot multiplies all but the ambient: (soft − ambient) = cos(angle)^e · (hard − ambient).
    hard, soft = render(client, hard_s), render(client, soft_s)
    e = soft_s["lights"][0]["exponent"]
    bright = inside & ((hard - ambient).min(-1) > 40) & (hard.max(-1) < 250)  # not clamped
    pred = (cos_angle[..., None] ** e) * (hard - ambient) + ambient
    d = np.abs(soft[bright] - pred[bright])
    print("spot: outside", np.abs(hard[outside] - ambient).max(), np.abs(soft[outside] - ambient).max(), "exponent max", d.max())
    assert d.max() <= 2.0, d.max()  # measured max 1.02 (two roundings and the icosphere's points)
    edge = math.cos(math.radians(cutoff)) ** e
    assert f"{edge:.2f}" in numbers(ENTRIES["spot"]["text"]), edge
    assert f"{cutoff:g}°" in ENTRIES["spot"]["text"]


# ---- normal and bump maps ----------------------------------------------------------------


def plane_texels(scene: dict):
    """The plane, rotated to face the eye (Rx 90°: object (x, 0, z) at world (x, −z, 0)),
    hit exactly; its UVs u = (x+1)/2, v = (1−z)/2; returns mask and the texel (row, col)
    of a 256² map whose row 0 is v = 1."""
    assert scene["model"]["rotate_deg"] == [90, 0, 0] and scene["mesh"]["primitive"] == "plane"
    s, o, d = rays(scene)
    t = -o[2] / d[..., 2]
    p = o + t[..., None] * d
    u, vv = (p[..., 0] + 1) / 2, (1 + p[..., 1]) / 2
    mask = (u > 0) & (u < 1) & (vv > 0) & (vv < 1)
    col = np.clip((u * 256).astype(int), 0, 255)
    row = np.clip(((1 - vv) * 256).astype(int), 0, 255)
    return mask, row, col


def test_normal_map_changes_only_where_the_map_is_not_flat_and_the_bump_map_matches_it(client):
    plain_s, normal_s, bump_s = (variant("maps", k) for k in ("no map", "normal map", "bump map"))
    assert normal_s["material"]["normal_map"]["texture"] == "builtin:bricks-normal"
    assert bump_s["material"]["bump_map"] == {"texture": "builtin:bricks", "strength": 4}
    plain, normal, bump = (render(client, s) for s in (plain_s, normal_s, bump_s))
    mask, row, col = plane_texels(plain_s)
    texels = builtin.bricks_normal()  # the map's own texels, from the function that makes it
    flat_texel = (texels == [128, 128, 255]).all(-1)
    # Two texels from any slope, so that bilinear filtering reads only flat texels.
    flat_core, slope_core = erode(flat_texel, 2), erode(~flat_texel, 1)
    m = erode(mask, 3)
    flat_px, slope_px = m & flat_core[row, col], m & slope_core[row, col]
    assert flat_px.sum() > 50000 and slope_px.sum() > 5000
    # A flat texel decodes to exactly (0, 0, 1): the same pixels as no map (measured max 0).
    assert np.abs(normal[flat_px] - plain[flat_px]).max() <= 1
    # On the bevels the normal tilts: measured 98 % of those pixels differ by more than 8/255.
    changed = np.abs(normal[slope_px] - plain[slope_px]).max(-1) > 8
    print("maps: flat", np.abs(normal[flat_px] - plain[flat_px]).max(), "changed", changed.mean(), "bump", np.abs(bump[m] - normal[m]).max())
    assert changed.mean() > 0.9, changed.mean()
    # The bump map is converted to that same normal map at strength 4 (measured max 0).
    assert np.abs(bump[m] - normal[m]).max() <= 1
    assert "strength 4" in ENTRIES["maps"]["text"]


# ---- cel --------------------------------------------------------------------------------


def test_cel_has_as_many_colours_as_bands_and_an_outline_of_its_width(client):
    sc = variant("cel", "4 bands, outline")
    cel = sc["cel"]
    assert cel["gradient"] is False and sc["lighting"] == "cel"
    assert f"“bands: {cel['bands']}”" in ENTRIES["cel"]["text"] and "four colours" in ENTRIES["cel"]["text"]
    img = render(client, sc)
    bg = np.round(255 * np.asarray([0.1, 0.1, 0.1]))
    surface = np.abs(img - bg).max(-1) > 0
    colours, counts = np.unique(img[surface].reshape(-1, 3), axis=0, return_counts=True)
    # The colours that cover at least 0.5 % of the object (MSAA blends the rest at band edges).
    main = {tuple(c) for c, k in zip(colours.astype(int), counts) if k >= 0.005 * surface.sum()}
    kd = np.asarray(sc["material"]["diffuse"])
    bands = {tuple(np.round(255 * kd * (i + 1) / cel["bands"]).astype(int)) for i in range(cel["bands"])}
    outline = tuple(np.round(255 * np.asarray(cel["outline"]["color"])).astype(int))
    assert main == bands | {outline}, (main, bands)
    # The outline: the first pixels in from the left of the middle row, as wide as width_px
    # (the silhouette is vertical there; MSAA softens its outer pixel).
    middle = img[img.shape[0] // 2]
    first = int(np.argmax(np.abs(middle - bg).max(-1) > 0))
    band_px = np.array([tuple(c) in bands for c in middle.astype(int)])
    run = int(np.argmax(band_px[first:]))
    print("cel main colours", sorted(main), "outline run", run)  # pixels until the first band colour (measured 4: 2 black, 2 blended)
    assert cel["outline"]["width_px"] <= run <= cel["outline"]["width_px"] + 1, run
    assert (middle[first:first + run].max(-1) <= 20).sum() >= cel["outline"]["width_px"] - 1

    reds_s = variant("cel", "the lecture's reds")
    assert "table" not in reds_s["cel"] and "bands" not in reds_s["cel"]
    reds = render(client, reds_s)
    on = erode(np.abs(reds - bg).max(-1) > 0, 3) & (reds[..., 0] > 8)
    assert on.sum() > 20000
    # The lecture's table is four reds whatever k_d is (k_d here is blue-green).
    assert reds[on][:, 1:].max() == 0 and len(np.unique(reds[on][:, 0])) > 30  # the gradient


# ---- mirror and glossy -----------------------------------------------------------------


def test_the_mirror_has_more_high_frequency_detail_than_the_glossy_reflection(client):
    mirror_s, glossy_s = variant("environment", "mirror"), variant("environment", "glossy")
    assert mirror_s["environment"]["reflect"]["roughness"] == 0 < glossy_s["environment"]["reflect"]["roughness"]
    _, mask, *_ = sphere_hits(mirror_s)
    m = erode(mask, 4)

    def energy(img):
        g = img.mean(-1)
        gx, gy = np.diff(g, axis=1)[:-1], np.diff(g, axis=0)[:, :-1]
        return float(np.mean((gx * gx + gy * gy)[m[:-1, :-1]]))

    mirror, glossy = energy(render(client, mirror_s)), energy(render(client, glossy_s))
    print("gradient energy", mirror, glossy)
    # Measured 20.2 and 1.77 (11×): the sharp horizon and sun against their blur.
    assert mirror > 5 * glossy, (mirror, glossy)


# ---- baked lighting ----------------------------------------------------------------------


def test_the_baked_scene_equals_the_live_one_at_the_bake_view_and_not_when_orbited(client):
    entry = ENTRIES["bake"]
    live_s = entry["variants"][0]["scene"]
    r = client.post("/v1/bake", json={"scene": live_s, "size": entry["bake"]["size"]})
    assert r.status_code in (200, 201), r.text
    baked_s = r.json()["scene"]
    assert baked_s["lighting"] == "unlit" and baked_s["material"]["diffuse_map"].startswith("sha256:")
    _, mask, *_ = sphere_hits(live_s)
    m = erode(mask, 3)
    live, baked = render(client, live_s), render(client, baked_s)
    d = np.abs(live - baked)[m]
    # docs/bake.md: 0.5/255 RMS at the bake view against the reference (max 6).  Against the
    # live render, measured RMS 0.42, max 3 (the highlight, where light changes fastest).
    assert math.sqrt(np.mean(d * d)) < 1.0 and d.max() <= 6, (math.sqrt(np.mean(d * d)), d.max())
    # Orbit 20° about y: the baked highlight stays where the bake saw it (docs/bake.md: 18/255
    # RMS at 512²; measured here 26.1 at this size and shininess).
    a = math.radians(20)
    eye = [3 * math.sin(a), 0, 3 * math.cos(a)]
    live2 = render(client, {**live_s, "camera": {"eye": eye}})
    baked2 = render(client, {**baked_s, "camera": {"eye": eye}})
    d2 = np.abs(live2 - baked2)[m]
    print("bake: at the view rms", math.sqrt(np.mean(d * d)), "max", d.max(), "orbited rms", math.sqrt(np.mean(d2 * d2)))
    assert math.sqrt(np.mean(d2 * d2)) > 10, math.sqrt(np.mean(d2 * d2))


# ---- energy ----------------------------------------------------------------------------


def reflected(scene: dict) -> float:
    """The highlight's sum over the exact sphere's pixels, from the closed form (directional
    light, k_d = 0): k_s·max(R·V, 0)^n, times (n+2)/(2π)·E·(N·L) when normalised."""
    s, mask, p, n, v = sphere_hits(scene)
    light = scene["lights"][0]
    l = -unit(np.asarray(light["direction"], float))
    n_dot_l = np.sum(n * l, -1)
    r = 2 * n_dot_l[..., None] * n - l
    k = scene["material"]["shininess"]
    spec = np.where(n_dot_l > 0, np.maximum(np.sum(r * v, -1), 0) ** k, 0)
    if scene["lighting"] == "normalized_phong":
        spec = spec * (k + 2) / (2 * math.pi) * light["specular"][1] * np.maximum(n_dot_l, 0)
    value = np.minimum(scene["material"]["specular"][1] * spec, 1.0)
    return float(255 * value[mask].sum())


def test_normalised_phong_keeps_its_energy_as_the_shininess_rises_and_phong_does_not(client):
    def total(label):
        sc = variant("energy", label)
        assert sc["material"]["diffuse"] == [0, 0, 0] and sc["material"]["ambient"] == [0, 0, 0]
        _, mask, *_ = sphere_hits(sc)
        got = float(render(client, sc)[..., 1][erode(mask, 2)].sum())
        want = reflected(sc)
        print(label, "sum", got, "closed form", want, got / want)
        # The service against the closed form: measured within 0.8 % (the rim is left out).
        assert abs(got - want) <= 0.02 * want, (label, got, want)
        return got

    plain = total("Phong, n = 100") / total("Phong, n = 10")
    normalised = total("normalised, n = 100") / total("normalised, n = 10")
    print("energy ratios n 100 / n 10: plain", plain, "normalised", normalised)
    # Measured 0.110 and 0.949: plain Phong loses nine tenths, the normalised lobe 5 %.
    assert plain < 0.15 and 0.8 < normalised < 1.2, (plain, normalised)
    assert "a tenth" in ENTRIES["energy"]["text"]
