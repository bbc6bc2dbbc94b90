"""pyrender's OffscreenRenderer on the same mesh and size (run in its own process by
bench/run.py and bench/fastpath.py).

    .venv/bin/python -m bench.peer_pyrender SCENE_JSON REPEATS
    .venv/bin/python -m bench.peer_pyrender --smoke

A normal map goes to pyrender as the material's normal texture, with the same UVs and
tangents; pyrender has no environment reflection, so that part of a scene is left out.

Prints one JSON object: per-repeat milliseconds for render (draw + readback, which
pyrender does together) and for the same PNG encode the service uses.  pyrender is a
bench-only dependency (requirements/bench.txt); ``--smoke`` prepares a 32² scene's mesh
and textures and stops before pyrender, saying so, so that it runs without it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

from bench import SMOKE_HELP
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.encode import encode_png
from server.geometry.primitives import build
from server.geometry.tangents import vertex_tangents
from server.scene.parse import parse_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", nargs="?", help="the scene, as JSON")
    ap.add_argument("repeats", nargs="?", type=int)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP + " (without pyrender)")
    args = ap.parse_args()
    if args.smoke:
        args.scene, args.repeats = json.dumps({"width": 32, "height": 32, "msaa": 0,
                                               "material": {"normal_map": {"texture": "builtin:bricks-normal"}}}), 1
    elif args.scene is None or args.repeats is None:
        ap.error("give SCENE_JSON and REPEATS, or --smoke")
    scene_json, repeats = json.loads(args.scene), args.repeats
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    s = parse_scene(scene_json, assets=assets)
    mesh = build(s.mesh, assets)
    extra, normal_image = {}, None
    if s.material.normal_map is not None:
        extra = {"texcoord_0": mesh.uvs, "tangents": vertex_tangents(mesh)}
        normal_image = np.ascontiguousarray(assets.image(s.material.normal_map.texture)[::-1])  # bottom row first, as ours
    if args.smoke:
        print(f"smoke run: a {s.width}² scene of {len(mesh.indices) // 3:,} triangles prepared; "
              "pyrender (a bench-only peer) is not run")
        return
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # before pyrender imports PyOpenGL
    try:
        import pyrender
    except ImportError as exc:
        sys.exit(f"pyrender is not installed (make bench, or pip install --require-hashes --no-deps -r requirements/bench.txt): {exc}")
    textures = {}
    if normal_image is not None:
        textures["normalTexture"] = pyrender.Texture(source=normal_image, source_channels="RGB")
    material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*s.material.diffuse, 1.0], **textures)
    prim = pyrender.Primitive(
        positions=mesh.positions, normals=mesh.normals, indices=mesh.indices, material=material, **extra
    )
    scene = pyrender.Scene(bg_color=[*s.background, 1.0], ambient_light=[0, 0, 0])
    scene.add(pyrender.Mesh([prim]))
    pose = np.eye(4)
    pose[:3, 3] = s.camera.eye
    scene.add(pyrender.PerspectiveCamera(yfov=np.radians(s.camera.fov_y_deg), znear=s.camera.near, zfar=s.camera.far), pose=pose)
    light_pose = np.eye(4)
    light_pose[:3, 3] = s.lights[0].position
    scene.add(pyrender.PointLight(color=[1, 1, 1], intensity=3.0e4), pose=light_pose)
    r = pyrender.OffscreenRenderer(s.width, s.height)
    out = {"render": [], "encode": [], "total": [], "renderer": None}
    for i in range(repeats + 1):
        t0 = time.perf_counter()
        color, _ = r.render(scene)
        t1 = time.perf_counter()
        encode_png(np.ascontiguousarray(color))
        t2 = time.perf_counter()
        if i:
            out["render"].append((t1 - t0) * 1e3)
            out["encode"].append((t2 - t1) * 1e3)
            out["total"].append((t2 - t0) * 1e3)
    from OpenGL import GL

    out["renderer"] = GL.glGetString(GL.GL_RENDERER).decode()
    r.delete()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
