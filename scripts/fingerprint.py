"""Fingerprints of what the service produces, to show a restructuring changed nothing.

    PYTHONPATH=/path/to/tree python scripts/fingerprint.py --out before.json
    python scripts/fingerprint.py --compare before.json after.json

Writes ``{name: sha256}`` (sorted) for, over a broad set of scenes:

- ``render/<scene>/bytes`` and ``/pixels``: the image bytes from POST /v1/render, and the
  decoded pixel bytes (decoded here, independently of the tree's encoder); ``/meta``: the
  status and the headers that are facts of the image (type, ETag, samples, pixels per
  triangle, warnings); an error answer hashes its JSON body instead;
- ``render/<scene>@<format>``: WebP and JPEG answers the same way;
- ``shader/<scene>/{key,vertex,fragment,sources}``: POST /v1/shader's composed program;
- ``compose/<key>/{vertex,fragment}``: the composer called directly, for each scene's
  program (``scene/``), its bake's (``bake/``) and its skybox's (``skybox/``), and the fixed
  programs (outline, uber, harness, prefilter); each entry point is looked up among candidate
  modules, then in any module of ``server.shading``, ``.scene``, ``.gpu`` or ``.render``: the
  ones used, and any not found (whose keys are then absent), go to the ``.meta.json``;
- ``bake/``, ``grade/``, ``compare/``, ``tradeoff/``: those routes' JSON answers (and the
  bake's PNG), with timings, request ids and whatever depends on timing removed;
- ``input/<section>/<name>``: the request bodies, so that a changed input is told apart
  from a changed output.

Everything runs in this process: the app from ``server.app.create_app`` under a TestClient,
its pool spawning real render processes (``--workers``), assets and jobs in a fresh
temporary directory.  The ``.meta.json`` beside the output has counts, the run time and
the entry points used; it is not part of the comparison.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import importlib
import json
import logging
import os
import pkgutil
import struct
import sys
import tempfile
import time
import zlib
from pathlib import Path

SIZE = 64
BASE = {"width": SIZE, "height": SIZE, "msaa": 0}

# Keys of an answer that depend on timing or on the run, never on what was rendered.
VOLATILE_KEYS = {"timings_ms", "time_ms", "times_ms", "bake_ms", "seconds", "request_id", "job", "url",
                 "created", "created_at", "updated_at", "started_at", "finished_at", "pid"}
# The trade-off's frontier and each point's "pareto" are decided by the measured times.
TRADEOFF_TIMED = {"frontier", "pareto"}
# Headers that are facts of the image (X-Shadeplay-Program and -Cache depend on which
# process took the job and on what ran before: left out).
IMAGE_HEADERS = ("content-type", "etag", "x-shadeplay-samples", "x-shadeplay-pixels-per-triangle",
                 "x-shadeplay-warning", "x-shadeplay-asset")


# --dump DIR: what each hash is of, one file per name, to diff where two runs differ.
DUMP: Path | None = None


def sha(data: bytes | str) -> str:
    return hashlib.sha256(data.encode() if isinstance(data, str) else data).hexdigest()


def put(out: dict, name: str, data: bytes | str) -> None:
    """out[name] = sha256 of data (and data into the dump directory)."""
    out[name] = sha(data)
    if DUMP is not None:
        path = DUMP / (name.replace("@", "_at_").replace(" ", "_").replace("·", ".") + ".txt")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data.encode() if isinstance(data, str) else data)


def canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def strip(obj, drop: set[str] = VOLATILE_KEYS):
    """``obj`` without the keys in ``drop``, at any depth."""
    if isinstance(obj, dict):
        return {k: strip(v, drop) for k, v in obj.items() if k not in drop}
    if isinstance(obj, list):
        return [strip(v, drop) for v in obj]
    return obj


def merge(base: dict, over: dict) -> dict:
    """``over`` laid over ``base``, objects merged key by key (as a grade lays overlays)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


# --- a PNG decoder of its own, so that /pixels does not depend on the tree's ---------------


def decode_png(data: bytes) -> bytes:
    """The raw pixel bytes of a PNG (colour types 0, 2, 4, 6; 8 or 16 bits; no interlace),
    row 0 first, with its shape as a prefix."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    w, h, bits, colour, _, _, interlace = header
    assert interlace == 0 and colour in (0, 2, 4, 6), header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    bpp = channels * bits // 8
    stride = w * bpp
    raw = zlib.decompress(b"".join(idat))
    out, prev = bytearray(), bytearray(stride)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line
        prev = line
    return f"{w}x{h}x{channels}x{bits}:".encode() + bytes(out)


def decode_other(data: bytes) -> bytes:
    import io

    from PIL import Image

    im = Image.open(io.BytesIO(data))
    im.load()
    return f"{im.size[0]}x{im.size[1]}:{im.mode}:".encode() + im.tobytes()


# --- the inputs ----------------------------------------------------------------------

DIRECTIONAL = {"type": "directional", "direction": [-1, -1, -1], "ambient": [0.05, 0.05, 0.05]}
POINT = {"type": "point", "position": [2, 3, 4], "ambient": [0.05, 0.05, 0.05],
         "attenuation": {"constant": 1, "linear": 0.05, "quadratic": 0.01}}
SPOT = {"type": "spot", "position": [0.5, 1, 3], "direction": [-0.15, -0.3, -1], "cutoff_deg": 25, "exponent": 4}
LIGHTS = {"directional": DIRECTIONAL, "point": POINT, "spot": SPOT}
MODELS = ("lambert", "phong", "blinn_phong", "normalized_phong", "normalized_blinn_phong", "ggx", "cel", "unlit")
SHADINGS = ("flat", "gouraud", "phong")
SKY = "builtin:sky"


def feature_scenes() -> dict[str, dict]:
    s: dict[str, dict] = {}
    for model in MODELS:
        for shading in SHADINGS:
            for light, spec in LIGHTS.items():
                s[f"matrix/{model}/{shading}/{light}"] = dict(BASE, lighting=model, shading=shading, lights=[spec])
    one = lambda **kw: dict(BASE, **kw)
    s |= {
        "default_512_sphere_at_64_msaa4": {"width": SIZE, "height": SIZE},
        "msaa/2": one(msaa=2), "msaa/4": one(msaa=4), "msaa/8": one(msaa=8),
        "supersample/2": one(quality={"supersample": 2}),
        "supersample/2_msaa4": one(msaa=4, quality={"supersample": 2}),
        "precision/rgba16f": one(quality={"precision": "rgba16f"}),
        "precision/rgba32f": one(quality={"precision": "rgba32f"}),
        "precision/rgba16f_png16": one(quality={"precision": "rgba16f", "png_bits": 16}),
        "precision/rgba32f_png16": one(quality={"precision": "rgba32f", "png_bits": 16}),
        "depth/reversed_float": one(mesh={"primitive": "torus"}, quality={"depth": "reversed_float"}),
        "mesh/cube": one(mesh={"primitive": "cube"}, model={"rotate_deg": [25, 35, 0]}, lights=[POINT]),
        "mesh/plane": one(mesh={"primitive": "plane", "segments": 8}, camera={"eye": [0, 2.5, 1.5]}, lights=[POINT]),
        "mesh/plane_gouraud_point": one(mesh={"primitive": "plane", "segments": 8}, camera={"eye": [0, 2.5, 1.5]},
                                        shading="gouraud", lights=[{"type": "point", "position": [0.3, 0.5, 0.2]}]),
        "mesh/torus": one(mesh={"primitive": "torus"}, model={"rotate_deg": [60, 0, 0]}),
        "mesh/torus_coarse_flat": one(mesh={"primitive": "torus", "major_sections": 12, "minor_sections": 6},
                                      shading="flat", lights=[DIRECTIONAL]),
        "mesh/teapot": one(mesh={"asset": "builtin:teapot"}, camera={"eye": [0, 1.5, 4]}),
        "mesh/sphere_sub1_flat": one(mesh={"primitive": "sphere", "subdivisions": 1}, shading="flat"),
        "mesh/sphere_sub3_gouraud": one(mesh={"primitive": "sphere", "subdivisions": 3}, shading="gouraud"),
        "model/transform": one(model={"translate": [0.2, -0.1, 0], "rotate_deg": [20, 30, 10], "scale": [1.3, 0.7, 1]},
                               lights=[POINT]),
        "model/mirrored": one(model={"scale": [-1, 1, 1]}, mesh={"primitive": "torus"}),
        "material/preset_gold": one(material={"preset": "gold"}),
        "material/preset_override": one(material={"preset": "bronze", "shininess": 10}),
        "material/diffuse_map": one(material={"diffuse": [1, 1, 1], "diffuse_map": "builtin:checker"}),
        "material/diffuse_map_cube": one(mesh={"primitive": "cube"}, model={"rotate_deg": [25, 35, 0]},
                                         material={"diffuse": [1, 1, 1], "diffuse_map": "builtin:checker"}),
        "normal_map/tangent": one(material={"normal_map": {"texture": "builtin:bricks-normal"}}, lights=[POINT]),
        "normal_map/tangent_strength": one(material={"normal_map": {"texture": "builtin:bricks-normal", "strength": 2.5}},
                                           lights=[SPOT]),
        "normal_map/object": one(material={"normal_map": {"texture": "builtin:bricks-normal", "space": "object",
                                                          "strength": 0.5}}),
        "normal_map/bump": one(material={"bump_map": {"texture": "builtin:bricks", "strength": 6}}, lights=[DIRECTIONAL]),
        "normal_map/bump_diffuse_map_plane": one(mesh={"primitive": "plane", "segments": 4}, camera={"eye": [0, 2.5, 1.5]},
                                                 material={"diffuse_map": "builtin:checker",
                                                           "bump_map": {"texture": "builtin:bricks"}}, lights=[POINT]),
        "normal_map/ggx_tangent": one(lighting="ggx", material={"roughness": 0.4,
                                                                "normal_map": {"texture": "builtin:bricks-normal"}}),
        "env/skybox": one(environment={"cubemap": SKY}),
        "env/mirror": one(environment={"cubemap": SKY, "reflect": {"strength": 0.7}}),
        "env/mirror_tint_no_skybox": one(environment={"cubemap": SKY, "skybox": False,
                                                      "reflect": {"tint": [1, 0.8, 0.6], "strength": 0.5}}),
        "env/glossy_prefiltered": one(environment={"cubemap": SKY, "reflect": {"roughness": 0.3}}),
        "env/glossy_monte_carlo": one(environment={"cubemap": SKY, "reflect": {"roughness": 0.3}},
                                      quality={"environment": "monte_carlo", "environment_samples": 16}),
        "env/ggx_ibl_split_sum": one(lighting="ggx", material={"roughness": 0.3, "metallic": 1, "f0": [0.95, 0.64, 0.54]},
                                     environment={"cubemap": SKY, "reflect": {}}),
        "env/ggx_ibl_monte_carlo": one(lighting="ggx", material={"roughness": 0.5},
                                       environment={"cubemap": SKY, "reflect": {}},
                                       quality={"environment": "monte_carlo", "environment_samples": 16}),
        "env/teapot_mirror_gouraud": one(mesh={"asset": "builtin:teapot"}, camera={"eye": [0, 1.5, 4]}, shading="gouraud",
                                         environment={"cubemap": SKY, "reflect": {"strength": 0.4}}),
        "env/skybox_srgb": one(environment={"cubemap": SKY}, output={"transform": "srgb"}),
        "cel/lecture": one(lighting="cel", cel={}),
        "cel/bands": one(lighting="cel", cel={"bands": 4, "exponent": 1}),
        "cel/table_no_gradient": one(lighting="cel", cel={"table": [[0.1, 0.1, 0.3], [0.3, 0.3, 0.8], [0.9, 0.9, 1]],
                                                          "gradient": False}),
        "cel/outline": one(lighting="cel", cel={"outline": {"width_px": 2}}, mesh={"primitive": "torus"}),
        "cel/outline_coloured_two_lights": one(lighting="cel", cel={"bands": 3, "outline": {"width_px": 3, "color": [0.2, 0, 0]}},
                                               lights=[DIRECTIONAL, POINT]),
        "falloff/windowed": one(lighting="normalized_blinn_phong",
                                lights=[{"type": "point", "position": [1, 1, 2], "diffuse": [8, 8, 8], "specular": [8, 8, 8],
                                         "falloff": {"form": "windowed", "range": 5}}]),
        "falloff/decay": one(lights=[{"type": "spot", "position": [0, 0, 3], "direction": [0, 0, -1], "cutoff_deg": 30,
                                      "falloff": {"form": "decay", "distance": 6, "decay": 2}, "diffuse": [6, 6, 6]}]),
        "falloff/physical_default_inverse_square": one(lighting="normalized_phong",
                                                       lights=[{"type": "point", "position": [1, 1, 2], "diffuse": [6, 6, 6]}]),
        "output/srgb": one(output={"transform": "srgb"}),
        "output/aces_exposure": one(output={"transform": "aces", "exposure": 1.5}),
        "output/exposure_only": one(output={"exposure": -1}),
        "conventions/no_specular_gate": one(lighting="phong", material={"shininess": 3},
                                            lights=[{"type": "point", "position": [4, 0.5, -1.5]}],
                                            conventions={"specular_gate": False}),
        "conventions/attenuate_ambient": one(lights=[dict(POINT, ambient=[0.3, 0.3, 0.3])],
                                             conventions={"attenuate_ambient": True}),
        "conventions/unclamped_attenuation": one(lights=[{"type": "point", "position": [1, 1, 2],
                                                          "attenuation": {"constant": 0.3, "linear": 0.1}}],
                                                 conventions={"clamp_attenuation": False}),
        "spot/soft_edge": one(lights=[dict(SPOT, inner_cutoff_deg=15)]),
        "spot/wide_cone": one(lights=[{"type": "spot", "position": [0, 0, 2.5], "direction": [0, 0, -1], "cutoff_deg": 90}]),
        "lights/eight_mixed": one(lights=[DIRECTIONAL, POINT, SPOT,
                                          {"type": "directional", "direction": [1, 0, -1], "diffuse": [0.2, 0.3, 0.1]},
                                          {"type": "point", "position": [-2, 1, 2], "diffuse": [0.3, 0.1, 0.1]},
                                          {"type": "point", "position": [0, -3, 2], "diffuse": [0.1, 0.1, 0.3]},
                                          dict(SPOT, position=[-0.5, -1, 3], direction=[0.15, 0.3, -1]),
                                          {"type": "directional", "direction": [0, 1, -0.5], "specular": [0, 0, 0]}]),
        "lights/none": one(lights=[], material={"ambient": [0.2, 0.1, 0.1]}),
        "space/world_phong": one(space="world", lights=[POINT, SPOT]),
        "space/world_gouraud": one(space="world", shading="gouraud", lights=[POINT]),
        "background/bright": one(background=[0.9, 0.8, 0.2], mesh={"primitive": "torus"}),
        "camera/narrow_offset": one(camera={"eye": [1, 1, 4], "target": [0.2, 0, 0], "fov_y_deg": 30, "near": 1, "far": 10}),
        "size/odd_96x48": dict(BASE, width=96, height=48),
        "warning/dense_mesh": one(mesh={"primitive": "sphere", "subdivisions": 7}, width=16, height=16),
    }
    return s


def shader_scenes(repo: Path) -> dict[str, dict]:
    """The student shaders: docs/examples/, tests/shader_corpus, tests/grading_corpus."""
    from support.grading_corpus import CASES
    from tests.shader_corpus import CORRECT, GRADING_MISTAKES, INTERFACE_MISTAKES

    sized = lambda sc: merge(BASE, sc)
    s: dict[str, dict] = {}
    ex = repo / "docs" / "examples"
    frag, vert = (ex / "blinn_phong.frag").read_text(), (ex / "passthrough.vert").read_text()
    s["examples/blinn_phong.frag"] = sized({"shader": {"fragment": frag}})
    s["examples/passthrough.vert"] = sized({"shader": {"vertex": vert}})
    s["examples/both"] = sized({"shader": {"fragment": frag, "vertex": vert}, "lights": [{"type": "point", "position": [2, 3, 4]}]})
    for name, (student, builtin) in sorted(CORRECT.items()):
        s[f"shader_corpus/{name}"] = sized(student)
        s[f"shader_corpus/{name}@builtin"] = sized(builtin)
    for name, (student, _) in sorted(INTERFACE_MISTAKES.items()):
        s[f"shader_corpus/mistake/{name}"] = sized(student)
    for name, (student, _) in sorted(GRADING_MISTAKES.items()):
        s[f"shader_corpus/grading_mistake/{name}"] = sized(student)
    for name, (submission, reference, _) in sorted(CASES.items()):
        s[f"grading_corpus/{name}"] = sized(merge(reference, submission))
    return s


def example_scenes() -> dict[str, dict]:
    """docs/examples/grade_folder.py's scenes (read from the file, not imported: it needs httpx)."""
    import ast

    repo = Path(os.environ.get("FINGERPRINT_TREE", "."))
    tree = ast.parse((repo / "docs" / "examples" / "grade_folder.py").read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) in ("SCENES", "REFERENCE"):
            out[node.targets[0].id] = ast.literal_eval(node.value)
    return out


def format_cases() -> dict[str, tuple[dict, str, str | None]]:
    """name -> (scene, Accept, ?quality)."""
    lit = dict(BASE, mesh={"primitive": "torus"}, lights=[POINT, DIRECTIONAL])
    return {
        "torus@webp": (lit, "image/webp", None),
        "torus@webp_q80": (lit, "image/webp", "80"),
        "torus@jpeg": (lit, "image/jpeg", None),
        "torus@jpeg_q50": (lit, "image/jpeg", "50"),
        "sky@webp": (dict(BASE, environment={"cubemap": SKY, "reflect": {}}), "image/webp", None),
        "png16@jpeg": (dict(BASE, quality={"precision": "rgba16f", "png_bits": 16}), "image/jpeg", None),
        "png16@webp": (dict(BASE, quality={"precision": "rgba32f", "png_bits": 16}), "image/webp", None),
        "accept_list_prefers_webp": (lit, "image/jpeg;q=0.5, image/webp", None),
        "accept_star": (lit, "*/*", None),
    }


def bake_cases() -> dict[str, dict]:
    return {
        "sphere_64": {"scene": BASE, "size": 64},
        "sphere_128": {"scene": dict(BASE, lights=[POINT, SPOT]), "size": 128},
        "sphere_diffuse_map_normal_map": {"scene": dict(BASE, material={"diffuse": [1, 1, 1], "diffuse_map": "builtin:checker",
                                                                        "normal_map": {"texture": "builtin:bricks-normal"}}),
                                          "size": 64},
        "torus_ggx": {"scene": dict(BASE, mesh={"primitive": "torus"}, lighting="ggx", material={"roughness": 0.4}), "size": 64},
        "cube": {"scene": dict(BASE, mesh={"primitive": "cube"}, model={"rotate_deg": [25, 35, 0]}), "size": 64},
        "teapot_gouraud": {"scene": dict(BASE, mesh={"asset": "builtin:teapot"}, shading="gouraud"), "size": 64},
        "plane_spot": {"scene": dict(BASE, mesh={"primitive": "plane"}, camera={"eye": [0, 2.5, 1.5]},
                                     lights=[{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0], "cutoff_deg": 40}]),
                       "size": 64},
        "cel_bands": {"scene": dict(BASE, lighting="cel", cel={"bands": 3}), "size": 64},
        "output_srgb": {"scene": dict(BASE, output={"transform": "srgb"}), "size": 64},
    }


def grade_cases() -> dict[str, dict]:
    from support.grading_corpus import CASES, STANDARD_SCENES
    from tests.shader_corpus import CORRECT, GRADING_MISTAKES

    out = {}
    for name, (submission, reference, _) in sorted(CASES.items()):
        out[f"grading_corpus/{name}"] = {"submission": submission, "reference": reference, "scenes": STANDARD_SCENES}
    # Every metric once, on the corpus's correct and one wrong submission.
    for metric in ("psnr", "max_abs", "ssim"):
        for name in ("correct", "R·V for N·H"):
            submission, reference, _ = CASES[name]
            out[f"metric/{metric}/{name}"] = {"submission": submission, "reference": reference,
                                              "scenes": STANDARD_SCENES[:2], "metric": metric}
    out["threshold_tolerance/spec_not_gated"] = {"submission": CASES["specular not gated"][0], "reference": {"lighting": "blinn_phong"},
                                                 "scenes": STANDARD_SCENES, "threshold": 0.05, "tolerance": 6}
    ex = example_scenes()
    frag = (Path(os.environ.get("FINGERPRINT_TREE", ".")) / "docs" / "examples" / "blinn_phong.frag").read_text()
    out["examples/grade_folder_blinn_phong.frag"] = {"submission": {"shader": {"fragment": frag}}, "reference": ex["REFERENCE"],
                                                     "scenes": ex["SCENES"], "metric": "flip"}
    for name, (student, expected) in sorted(GRADING_MISTAKES.items()):
        out[f"shader_corpus/{name}"] = {"submission": {"shader": student["shader"]}, "reference": {"shader": CORRECT[expected][0]["shader"]},
                                        "scenes": [merge(BASE, {k: v for k, v in student.items() if k != "shader"})]}
    out["error/no_scene_compiles"] = {"submission": {"shader": {"fragment": "void main() { nope }"}}, "reference": {},
                                      "scenes": [BASE]}
    return out


def compare_cases() -> dict[str, dict]:
    from tests.shader_corpus import CORRECT

    out = {name: {"a": merge(BASE, builtin), "b": merge(BASE, student)} for name, (student, builtin) in sorted(CORRECT.items())}
    out["blinn_vs_phong"] = {"a": dict(BASE, lighting="blinn_phong"), "b": dict(BASE, lighting="phong"), "tolerance": 0}
    out["same_scene"] = {"a": BASE, "b": dict(BASE)}
    out["msaa_4_vs_0_tol_8"] = {"a": dict(BASE, msaa=4), "b": BASE, "tolerance": 8}
    return out


def tradeoff_cases() -> dict[str, dict]:
    return {
        "msaa_shading": {"scene": BASE, "repeats": 1, "knobs": {"msaa": [0, 4], "shading": ["flat", "phong"]}},
        "supersample_tessellation": {"scene": BASE, "repeats": 1, "knobs": {"supersample": [1, 2], "tessellation": [2, 4]}},
        "precision": {"scene": dict(BASE, lights=[POINT]), "repeats": 1, "knobs": {"precision": ["rgba8", "rgba32f"]}},
        "bake": {"scene": BASE, "repeats": 1, "knobs": {"bake": [0, 64]}},
        "glossy_environment": {"scene": dict(BASE, environment={"cubemap": SKY, "reflect": {"roughness": 0.4}}), "repeats": 1,
                               "knobs": {"environment": ["prefiltered", 8]}},
    }


# --- the composer, called directly -----------------------------------------------------

# Where each entry point was before the restructuring, and where it may go (first found wins;
# then any module of these packages that defines the name).
CANDIDATES = {
    "parse_scene": ["server.scene.parse"],
    "FeatureKey": ["server.shading.features", "server.shading.keys", "server.shading.program_keys"],
    "program_source": ["server.shading.compose", "server.shading.program"],
    "OutlineKey": ["server.shading.features", "server.shading.keys", "server.shading.program_keys"],
    "skybox_key": ["server.shading.features", "server.shading.keys", "server.shading.program_keys"],
    "UBER": ["server.shading.uber"],
    "bake_key": ["server.gpu.bake", "server.shading.bake", "server.shading.keys", "server.shading.features",
                 "server.render.bake"],
    "harness_key": ["server.gpu.harness", "server.shading.harness", "server.shading.keys", "server.shading.features"],
    "PrefilterKey": ["server.gpu.ibl", "server.shading.ibl", "server.shading.keys", "server.shading.features"],
}
SEARCH_PACKAGES = ("server.shading", "server.scene", "server.gpu", "server.render")


def find(name: str, used: dict) -> object:
    failures = []
    for mod in CANDIDATES.get(name, []):
        try:
            m = importlib.import_module(mod)
        except ImportError as exc:
            failures.append(f"{mod}: {exc}")
            continue
        if hasattr(m, name):
            used[name] = mod
            return getattr(m, name)
    for pkg in SEARCH_PACKAGES:
        try:
            p = importlib.import_module(pkg)
        except ImportError:
            continue
        for info in pkgutil.walk_packages(p.__path__, pkg + "."):
            try:
                m = importlib.import_module(info.name)
            except Exception as exc:  # noqa: BLE001 - a module that cannot load here holds no entry point
                failures.append(f"{info.name}: {exc}")
                continue
            if name in vars(m):
                used[name] = info.name
                return vars(m)[name]
    raise LookupError(f"no module defines {name} ({'; '.join(failures) or 'no candidate failed to import'})")


def composed_programs(scenes: dict[str, dict], used: dict, out: dict) -> None:
    from server.config import Settings

    def optional(name: str):
        """A fixed program's entry point, or None (its keys then go missing from the output)."""
        try:
            return find(name, used)
        except LookupError as exc:
            used[name] = f"NOT FOUND: {exc}"
            return None

    parse_scene, feature_key, program_source = (find(n, used) for n in ("parse_scene", "FeatureKey", "program_source"))
    settings = Settings()
    bake_key, skybox_key = optional("bake_key"), optional("skybox_key")
    keys: dict[str, object] = {}
    for name, body in scenes.items():
        try:
            scene = parse_scene(copy.deepcopy(body), settings)
        except Exception as exc:  # noqa: BLE001 - a rejected scene composes nothing
            put(out, f"compose/scene/{name}/error", type(exc).__name__ + ":" + str(exc))
            continue
        keys[f"scene/{name}"] = feature_key.of(scene)
        if bake_key is not None:
            try:
                keys[f"bake/{name}"] = bake_key(scene)
            except Exception as exc:  # noqa: BLE001 - a scene a bake refuses
                put(out, f"compose/bake/{name}/error", type(exc).__name__ + ":" + str(exc))
        if skybox_key is not None:
            keys[f"skybox/{name}"] = skybox_key(scene)
    for name, entry, make in (("outline", "OutlineKey", lambda f: f()), ("uber", "UBER", lambda f: f),
                              ("ibl_prefilter", "PrefilterKey", lambda f: f())):
        found = optional(entry)
        if found is not None:
            keys[name] = make(found)
    harness_key = optional("harness_key")
    for lighting in MODELS[:-1] if harness_key is not None else ():
        for function in ("reflect", "distance_factor", "spot", "numerics"):
            keys[f"harness/{lighting}/{function}"] = harness_key(lighting, function)
    for name, key in keys.items():
        try:
            vertex, fragment = program_source(key)
        except Exception as exc:  # noqa: BLE001 - recorded, not fatal: it is a fact of the tree
            put(out, f"compose/{name}/error", type(exc).__name__ + ":" + str(exc))
            continue
        put(out, f"compose/{name}/vertex", vertex.source + "\0" + canonical(vertex.sources))
        put(out, f"compose/{name}/fragment", fragment.source + "\0" + canonical(fragment.sources))


# --- the HTTP side --------------------------------------------------------------------


# name -> status of each error answer (in the .meta.json: a 503 or 504 there is the
# machine's load, not the tree's behaviour; run again).
ERRORS: dict[str, int] = {}


def error_or(r, out: dict, name: str) -> bool:
    """Hash an error answer (status and body without its request id); True if it was one."""
    if r.status_code < 400:
        return False
    try:
        body = strip(r.json())
    except ValueError:
        body = r.text
    put(out, f"{name}/error", f"{r.status_code}\0" + canonical(body))
    ERRORS[name] = r.status_code
    return True


def image_answer(r, out: dict, name: str, decode) -> None:
    if error_or(r, out, name):
        return
    put(out, f"{name}/bytes", r.content)
    put(out, f"{name}/pixels", decode(r.content))
    put(out, f"{name}/meta", canonical({"status": r.status_code, **{h: r.headers.get(h) for h in IMAGE_HEADERS}}))


def json_answer(r, out: dict, name: str, drop: set[str] = VOLATILE_KEYS) -> None:
    if error_or(r, out, name):
        return
    put(out, f"{name}/json", f"{r.status_code}\0" + canonical(strip(r.json(), drop)))


def run(workers: int, only: str | None, progress) -> tuple[dict, dict]:
    # Fresh stores each run: a bake's status (201 new, 200 stored before) depends on them.
    os.environ["SHADEPLAY_ASSET_DIR"] = tempfile.mkdtemp(prefix="fingerprint-assets-")
    os.environ["SHADEPLAY_JOBS_DB"] = os.path.join(tempfile.mkdtemp(prefix="fingerprint-jobs-"), "jobs.sqlite3")
    from fastapi.testclient import TestClient

    import server
    from server.app import create_app
    from server.config import Settings

    repo = Path(server.__file__).resolve().parents[1]
    os.environ["FINGERPRINT_TREE"] = str(repo)
    sys.path.insert(0, str(repo))  # its tests/ and support/ (the corpora), the same tree's
    want = lambda section: only is None or section.startswith(only) or only.startswith(section)
    out: dict[str, str] = {}
    used: dict[str, str] = {}
    scenes = feature_scenes() | shader_scenes(repo)
    for i, body in enumerate(example_scenes()["SCENES"]):
        scenes[f"examples/grade_folder/scene{i}"] = body
    counts: dict[str, int] = {}
    for name, body in scenes.items():
        put(out, f"input/scene/{name}", canonical(body))
    if want("compose"):
        composed_programs(scenes, used, out)
    # The access log's durations and request ids are not fingerprinted: keep stderr for progress.
    logging.getLogger("httpx2").setLevel(logging.WARNING)
    logging.getLogger("httpx").setLevel(logging.WARNING)
    # Budgets far above any of these renders: a timeout, or an admission refusal (which scales
    # with the calibration render's speed under load), would be a fact of the machine's load.
    settings = Settings(workers=workers, cpu_workers=1, log_level="WARNING", render_timeout_s=120.0,
                        request_timeout_s=300.0, tradeoff_timeout_s=600.0, long_request_timeout_s=900.0)
    with TestClient(create_app(settings)) as client:
        if want("render") or want("shader"):
            for n, (name, body) in enumerate(scenes.items()):
                progress(f"render {n + 1}/{len(scenes)} {name}")
                if want("render"):
                    image_answer(client.post("/v1/render", json=body), out, f"render/{name}", decode_png)
                if want("shader"):
                    r = client.post("/v1/shader", json=body)
                    if not error_or(r, out, f"shader/{name}"):
                        prog = r.json()
                        for part in ("key", "vertex", "fragment", "sources"):
                            put(out, f"shader/{name}/{part}", canonical(prog.get(part)))
            counts["scenes"] = len(scenes)
        if want("render"):
            for name, (body, accept, quality) in format_cases().items():
                put(out, f"input/format/{name}", canonical([body, accept, quality]))
                r = client.post("/v1/render", json=body, headers={"Accept": accept},
                                params={"quality": quality} if quality else None)
                image_answer(r, out, f"render/{name}", decode_png if r.content[:4] == b"\x89PNG" else decode_other)
            counts["formats"] = len(format_cases())
        sections = [("bake", bake_cases, "/v1/bake"), ("grade", grade_cases, "/v1/grade"),
                    ("compare", compare_cases, "/v1/compare"), ("tradeoff", tradeoff_cases, "/v1/tradeoff")]
        for section, cases, path in sections:
            if not want(section):
                continue
            items = cases()
            counts[section] = len(items)
            for n, (name, body) in enumerate(items.items()):
                progress(f"{section} {n + 1}/{len(items)} {name}")
                put(out, f"input/{section}/{name}", canonical(body))
                drop = VOLATILE_KEYS | TRADEOFF_TIMED if section == "tradeoff" else VOLATILE_KEYS
                json_answer(client.post(path, json=body), out, f"{section}/{name}", drop)
                if section == "bake":
                    r = client.post(path, json=body, headers={"Accept": "image/png"})
                    image_answer(r, out, f"bake/{name}/png", decode_png)
    meta = {"server": server.__file__, "entry_points": used, "counts": counts, "hashes": len(out), "errors": ERRORS}
    load = {k: v for k, v in ERRORS.items() if v in (503, 504)}
    if load:
        print(f"WARNING: answers the load may have caused (run again): {load}", file=sys.stderr)
    return dict(sorted(out.items())), meta


def compare(a_path: str, b_path: str) -> int:
    a, b = json.loads(Path(a_path).read_text()), json.loads(Path(b_path).read_text())
    only_a, only_b = sorted(set(a) - set(b)), sorted(set(b) - set(a))
    differ = sorted(k for k in set(a) & set(b) if a[k] != b[k])
    for label, keys in (("only in " + a_path, only_a), ("only in " + b_path, only_b), ("different", differ)):
        for k in keys:
            print(f"{label}: {k}")
    print(f"{len(set(a) & set(b)) - len(differ)} equal, {len(differ)} different, {len(only_a)} only in the first, "
          f"{len(only_b)} only in the second")
    return 1 if differ or only_a or only_b else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", help="write the hashes here (and NAME.meta.json beside); default: stdout")
    ap.add_argument("--workers", type=int, default=1, help="render processes of the app's pool")
    ap.add_argument("--only", help="one section: compose, render, shader, bake, grade, compare, tradeoff")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two outputs instead")
    ap.add_argument("--dump", type=Path, help="also write what each hash is of into this directory")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    global DUMP
    DUMP = args.dump
    if args.compare:
        return compare(*args.compare)
    t0 = time.monotonic()
    progress = (lambda msg: None) if args.quiet else (lambda msg: print(f"[{time.monotonic() - t0:6.1f}s] {msg}", file=sys.stderr))
    hashes, meta = run(args.workers, args.only, progress)
    meta["seconds"] = round(time.monotonic() - t0, 1)
    text = json.dumps(hashes, indent=1, sort_keys=True) + "\n"
    if args.out:
        Path(args.out).write_text(text)
        Path(args.out).with_suffix(".meta.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")
    else:
        sys.stdout.write(text)
    print(json.dumps(meta, sort_keys=True), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
