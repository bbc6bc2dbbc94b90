"""pyrender's OffscreenRenderer on the same mesh and size (run in its own process).

A normal map goes to pyrender as the material's normal texture, with the same UVs and
tangents; pyrender has no environment reflection, so that part of a scene is left out.

Prints one JSON object: per-repeat milliseconds for render (draw + readback, which
pyrender does together) and for the same PNG encode the service uses.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402
import pyrender  # noqa: E402

from server.assets.library import Assets  # noqa: E402
from server.assets.store import AssetStore  # noqa: E402
from server.encode import encode_png  # noqa: E402
from server.geometry.primitives import build  # noqa: E402
from server.geometry.tangents import vertex_tangents  # noqa: E402
from server.scene.parse import parse_scene  # noqa: E402


def main() -> None:
    scene_json, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
    assets = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
    s = parse_scene(scene_json, assets=assets)
    mesh = build(s.mesh, assets)
    extra, textures = {}, {}
    if s.material.normal_map is not None:
        extra = {"texcoord_0": mesh.uvs, "tangents": vertex_tangents(mesh)}
        image = assets.image(s.material.normal_map.texture)[::-1]  # bottom row first, as ours
        textures["normalTexture"] = pyrender.Texture(source=np.ascontiguousarray(image), source_channels="RGB")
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
