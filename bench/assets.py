"""What uploading and first use of big assets cost: a 1 M-face mesh (binary PLY) and a
6 × 1024² cubemap (six PNGs), through a real server on loopback.

    .venv/bin/python bench/assets.py
"""

from __future__ import annotations

import io
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import trimesh  # noqa: E402
from PIL import Image  # noqa: E402

from server.assets import builtin  # noqa: E402
from tests.live import LiveServer  # noqa: E402


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    mesh = trimesh.creation.torus(0.7, 0.3, major_sections=1000, minor_sections=500)
    ply = trimesh.exchange.ply.export_ply(mesh, encoding="binary")
    faces = {}
    for name, face in zip(("px", "nx", "py", "ny", "pz", "nz"), builtin.cube_faces(builtin.sky_radiance, 1024)):
        buf = io.BytesIO()
        Image.fromarray(face).save(buf, "PNG")
        faces[name] = (f"{name}.png", buf.getvalue())
    cube_bytes = sum(len(v[1]) for v in faces.values())
    with tempfile.TemporaryDirectory() as d:
        server = LiveServer(workers=1, asset_dir=d, png_cache_bytes="0", log_level="WARNING")
        try:
            c = server.client
            r, t_mesh = timed(lambda: c.post("/v1/assets", files={"file": ("torus.ply", ply)}))
            mesh_id = r.json()["id"]
            r, t_cube = timed(lambda: c.post("/v1/assets", files=faces))
            cube_id = r.json()["id"]
            scene_mesh = {"mesh": {"asset": mesh_id}, "width": 512, "height": 512}
            _, first_mesh = timed(lambda: c.post("/v1/render", json=scene_mesh))
            _, again_mesh = timed(lambda: c.post("/v1/render", json=dict(scene_mesh, background=[0, 0, 0])))
            scene_cube = {"environment": {"cubemap": cube_id, "reflect": {"strength": 0.8}}, "width": 512, "height": 512}
            _, first_cube = timed(lambda: c.post("/v1/render", json=scene_cube))
            _, again_cube = timed(lambda: c.post("/v1/render", json=dict(scene_cube, background=[0, 0, 0])))
            stored = {p.name: p.stat().st_size for p in Path(d).glob("*.npz")}
        finally:
            server.stop()
    print("| asset | upload size | upload (store) | first render 512² | next render 512² |")
    print("|---|---:|---:|---:|---:|")
    print(f"| torus, {len(mesh.faces):,} faces, binary PLY | {len(ply) / 2**20:.1f} MiB | {t_mesh:.2f} s | {first_mesh:.2f} s | {again_mesh:.2f} s |")
    print(f"| cubemap 6 × 1024², PNG | {cube_bytes / 2**20:.1f} MiB | {t_cube:.2f} s | {first_cube:.2f} s | {again_cube:.2f} s |")
    print("stored:", {k[:12]: f"{v / 2**20:.1f} MiB" for k, v in stored.items()})


if __name__ == "__main__":
    main()
