"""Random sequences of every job kind on ONE render process, each answer checked byte for
byte against the same job on a fresh renderer (docs/reliability.md, "GPU memory and GL
state").

A hypothesis RuleBasedStateMachine drives a WorkerPool of one process, as the service
runs it, with a GPU cache small enough that textures, cubemaps and image-based lighting's
levels are evicted and made again all along: renders of every feature (each lighting
model, shading mode and light type, normal and bump maps, a cubemap skybox, reflection,
GGX's image-based lighting, cel's outline, float targets, supersampling, reversed Z, a
mirrored model), bakes, student shaders (one that works, one that does not compile, one
that reads a uniform nobody supplies) and a render that sleeps past its timeout (the test
hook), so that the process is killed and replaced.  The fresh answer of each distinct job
comes from the same job function on a renderer of its own (a new GL context, empty
caches), made once and remembered.  What it found: a bake, then a GGX render with
``environment.reflect`` was a 502 (the GL state leaked; server/gpu/state.py).
"""

from __future__ import annotations

import asyncio
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, precondition, rule, run_state_machine_as_test

from server.assets.store import cubemap_asset, image_asset
from server.errors import RenderFailed, ShadeplayError
from server.gpu.bake import bake
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene
from server.scene.schema import Scene
from server.worker.pool import WorkerPool
from server.render.dispatch import render_job

SIZE = {"width": 24, "height": 24}
SKY = "builtin:sky"
# Room for about one prefiltered sky beside a few small textures: entries go and come back.
CACHE_MB = 5
TIMEOUT_S = 60.0  # the pool's; the sleeping render gets SLEEP_TIMEOUT_S
SLEEP_TIMEOUT_S = 1.0
GOOD_FRAGMENT = """#version 410 core
in vec3 v_normal;
out vec4 frag_color;
void main() { frag_color = vec4(0.5 + 0.5 * normalize(v_normal), 1.0); }
"""
BROKEN_FRAGMENT = "#version 410 core\nout vec4 frag_color;\nvoid main() { frag_color = vec4(oops, 1.0); }\n"
FOREIGN_FRAGMENT = """#version 410 core
uniform vec3 u_nobody_supplies_this;
out vec4 frag_color;
void main() { frag_color = vec4(u_nobody_supplies_this, 1.0); }
"""


def _renders(cube: str, image: str) -> dict[str, dict]:
    spot = {"type": "spot", "position": [0, 0, 4], "direction": [0, 0, -1], "cutoff_deg": 25}
    point = {"type": "point", "position": [3, 3, 4]}
    directional = {"type": "directional", "direction": [-1, -1, -1]}
    env = {"cubemap": SKY, "skybox": True, "reflect": {"strength": 0.5, "roughness": 0.3}}
    ibl = {"cubemap": SKY, "skybox": False, "reflect": {}}
    jobs = {
        "lambert flat directional": {"lighting": "lambert", "shading": "flat", "lights": [directional]},
        "phong gouraud point": {"lighting": "phong", "shading": "gouraud", "lights": [point]},
        "blinn-phong spot": {"lighting": "blinn_phong", "lights": [spot], "msaa": 4},
        "normalized phong": {"lighting": "normalized_phong", "lights": [point]},
        "normalized blinn-phong, world space": {"lighting": "normalized_blinn_phong", "space": "world"},
        "cel outline, mirrored": {"lighting": "cel", "cel": {"outline": {"width_px": 2}}, "model": {"scale": [-1, 1, 1]}},
        "unlit diffuse map": {"lighting": "unlit", "material": {"diffuse_map": image}},
        "normal map": {"material": {"normal_map": {"texture": "builtin:bricks-normal"}}},
        "bump map": {"material": {"bump_map": {"texture": "builtin:bricks", "strength": 2}}},
        "skybox and glossy reflection": {"environment": env},
        "uploaded cubemap, mirror": {"environment": {"cubemap": cube, "skybox": True, "reflect": {}}},
        "ggx ibl": {"lighting": "ggx", "lights": [], "msaa": 0, "environment": ibl},
        "ggx ibl, uploaded cubemap, rgba32f": {"lighting": "ggx", "environment": {"cubemap": cube, "reflect": {}},
                                              "quality": {"precision": "rgba32f", "png_bits": 16}},
        "rgba16f, reversed z": {"quality": {"precision": "rgba16f", "depth": "reversed_float"}},
        "supersample 2, msaa 2": {"msaa": 2, "quality": {"supersample": 2}},
        "good student shader": {"shader": {"fragment": GOOD_FRAGMENT}},
        "student shader that does not compile": {"shader": {"fragment": BROKEN_FRAGMENT}},
        "student shader reading a foreign uniform": {"shader": {"fragment": FOREIGN_FRAGMENT}},
    }
    # Validated as the web process validates them (defaults filled in: the cel table, ...).
    return {name: parse_scene(SIZE | fields) for name, fields in jobs.items()}


BAKES = {
    "bake blinn-phong 32": ({"lights": [{"type": "point", "position": [3, 3, 4]}]}, 32),
    "bake ggx with reflection 64": ({"lighting": "ggx", "environment": {"cubemap": SKY, "skybox": False, "reflect": {}}}, 64),
}


def _answer(call):
    """A job's answer as comparable data: its bytes and what a client sees, or its error."""
    try:
        return ("ok", *call())
    except ShadeplayError as exc:
        return ("error", exc.type, exc.message, exc.loc, exc.errors)
    except RenderFailed as exc:
        return ("failed", str(exc))


def _render_answer(png: bytes, meta: dict) -> tuple:
    return png, {k: meta[k] for k in ("warnings", "samples", "faces", "key")}


class _Fresh:
    """Each distinct job's answer on a renderer of its own, made once."""

    def __init__(self, assets) -> None:
        self.assets, self.answers = assets, {}

    def _on_new_renderer(self, job):
        r = Renderer(assets=self.assets)
        try:
            return _answer(lambda: job(r))
        finally:
            r.ctx.release()

    def render(self, name: str, scene: dict):
        if name not in self.answers:
            self.answers[name] = self._on_new_renderer(lambda r: _render_answer(*render_job(r, scene)))
        return self.answers[name]

    def bake(self, name: str, scene: dict, size: int):
        if name not in self.answers:
            self.answers[name] = self._on_new_renderer(lambda r: (bake(r, Scene.model_validate(scene), size).pixels.tobytes(),))
        return self.answers[name]


@pytest.fixture(scope="module")
def uploads(assets):
    rng = np.random.default_rng(7)
    cube = assets.put("cubemap", *cubemap_asset(rng.integers(0, 256, (6, 32, 32, 3), dtype=np.uint8)))[0]
    image = assets.put("image", *image_asset(rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)))[0]
    return cube, image


@pytest.fixture(scope="module")
def one_process():
    loop = asyncio.new_event_loop()
    config = {"asset_dir": os.environ["SHADEPLAY_ASSET_DIR"], "gpu_cache_mb": CACHE_MB}
    pool = WorkerPool(1, TIMEOUT_S, config=config)
    loop.run_until_complete(pool.start())
    yield pool, loop
    loop.run_until_complete(pool.close())
    loop.close()


def test_random_job_sequences_on_one_process_answer_as_a_fresh_one(one_process, uploads, assets):
    pool, loop = one_process
    renders = _renders(*uploads)
    fresh = _Fresh(assets)
    log: list[str] = []

    class OneRenderProcess(RuleBasedStateMachine):
        def __init__(self) -> None:
            super().__init__()
            self.timeouts = 0

        @rule(name=st.sampled_from(sorted(renders)))
        def render(self, name):
            log.append(name)

            def job():
                out = loop.run_until_complete(pool.render(renders[name]))
                return _render_answer(out.png, out.meta)

            got = _answer(job)
            assert got == fresh.render(name, renders[name]), f"{name} after {log[-8:-1]}"

        @rule(name=st.sampled_from(sorted(BAKES)))
        def bake(self, name):
            log.append(name)
            fields, size = BAKES[name]
            scene = parse_scene(SIZE | fields).model_dump(mode="json")  # as POST /v1/bake sends it
            got = _answer(lambda: (loop.run_until_complete(pool.bake(scene, size))[0].tobytes(),))
            assert got == fresh.bake(name, scene, size), f"{name} after {log[-8:-1]}"

        @precondition(lambda self: self.timeouts == 0)
        @rule()
        def sleep_past_the_timeout(self):
            log.append("timeout")
            self.timeouts += 1
            restarts = pool.restarts
            pool.render_timeout_s = SLEEP_TIMEOUT_S
            try:
                got = _answer(lambda: loop.run_until_complete(pool.render(parse_scene(SIZE), debug={"sleep_s": 30})))
            finally:
                pool.render_timeout_s = TIMEOUT_S
            assert got[:2] == ("error", "render_timeout") and pool.restarts == restarts + 1

    run_state_machine_as_test(OneRenderProcess, settings=settings(
        max_examples=10, stateful_step_count=15, deadline=None, derandomize=True, database=None,
        suppress_health_check=list(HealthCheck),
    ))
    kinds = set(log)
    print(f"{len(log)} jobs, {len(kinds)} distinct: {sorted(kinds)}")
    assert kinds == set(renders) | set(BAKES) | {"timeout"}, sorted(kinds)  # every job kind ran
