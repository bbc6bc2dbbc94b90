"""The scene that shows a baked map (/v1/bake, docs/bake.md), and the map's size limits.
Plain data: the web process builds it without touching GL."""

from __future__ import annotations

from server.scene.schema import Scene

MIN_BAKE_SIDE, DEFAULT_BAKE_SIDE = 16, 1024
# A 2048² map is 4 M texels (12 MiB as an asset); its bake takes about 0.5 s here.
MAX_BAKE_SIDE = 2048


def baked_scene(scene: Scene, asset_id: str) -> dict:
    """The scene that shows the baked map: unlit, per fragment, the map as its diffuse map
    with k_d = 1, no lights, no reflection (it is in the map); camera, mesh, model, size
    and quality as they were."""
    out = scene.model_dump(mode="json", exclude_defaults=True)
    for gone in ("cel", "shader", "space"):
        out.pop(gone, None)
    out.update(lighting="unlit", shading="phong", lights=[], material={"diffuse": [1.0, 1.0, 1.0], "diffuse_map": asset_id})
    env = scene.environment
    if env is not None:
        if env.skybox:
            out["environment"] = {"cubemap": env.cubemap, "skybox": True}
        else:
            out.pop("environment")
    return out
