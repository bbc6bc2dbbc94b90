"""Admission by cost: a job's work estimated from its validated scene before it is queued,
and a 422 for work that cannot finish within its timeout on this deployment.

Pure Python on the Scene (the web process never imports server.gpu).  The estimate is in
milliseconds on the machine where the coefficients were measured (docs/reliability.md,
"Admission by cost", has the measurements and the fit); the render processes' own
calibration render (``WorkerPool.calibration``: a 256² default scene after the 16²
warm-up) scales it to this deployment: ``speed = calibration job_ms / CALIBRATION_MS``.

    render = FIXED·programs + (PIXEL + SUPERSAMPLE if s > 1)·R + PIXEL·MSAA·S·R
             + LOOKUP·R·c·E + TRIANGLE·T + IBL / PREFILTER / GLOSSY_MIP (once per process)
    R = width·height·s² (s: quality.supersample), S = MSAA samples used (0 without), c = the
    share of the image the mesh's bounding sphere covers, E = Monte Carlo environment lookups
    per fragment (N, GGX 2N), T = the mesh's triangles (twice with an outline); programs:
    the mesh's, the outline's, the skybox's.

A grade's pair adds COMPARE per pixel (the metrics run on the render process); a sweep
adds its float64 reference, REFERENCE_RAY per ray (16 a pixel), and its bakes.

Refused (422 validation_error, ``errors[0].type`` "too_expensive", ``loc`` the field that
costs most) above SAFETY × the timeout the work runs under: the estimate is within
0.58–2.15× of the measured time, and render processes share the CPU cores.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from server.errors import ShadeplayError
from server.protocol import Bake, GradePair, Render, TradeoffReference, TradeoffSetting
from server.quality.grading import overlay
from server.scene.parse import parse_scene, scene_hash
from server.scene.schema import Scene

# --- coefficients: ms on the measuring machine (2 cores shared with other work, llvmpipe),
# fitted to 15 cases each rendered once on a fresh pool of 2 render processes, as deployed
# (docs/reliability.md, "Admission by cost": the measurements and the fit).
CALIBRATION_MS = 25.0  # WorkerPool.calibration's job_ms there (its 256² msaa-0 scene; median, 13–172 ms)
FIXED_MS = 100.0  # per program a render uses (mesh, outline, skybox): compile, first draw, the hand-off
PIXEL_MS = 100e-6  # per rendered pixel: clear, draw, resolve, read back, encode
MSAA_PER_SAMPLE = 0.3  # the pixel cost's share per MSAA sample used (msaa 4: 2.2×)
SUPERSAMPLE_MS = 100e-6  # per rendered pixel when supersampling: the float read-back and the box filter
LOOKUP_MS = 300e-6  # per covered fragment and Monte Carlo environment lookup
TRIANGLE_MS = 2e-3  # per triangle on its first render in a process: built, uploaded, drawn
IBL_MS = 1000.0  # GGX lit by its environment: the irradiance and DFG tables, once per process
PREFILTER_MS = 1500.0  # and for the split sum, the cubemap's prefiltered levels
GLOSSY_MIP_MS = 400.0  # the lecture's prefiltered glossy reflection: the cubemap's mipmaps
COMPARE_MS = 4e-3  # per pixel of a graded pair's metrics (FLIP, SSIM, ...: numpy on the render process)
REFERENCE_RAY_MS = {"plain": 2e-3, "ibl": 0.12, "glossy": 0.5}  # a sweep's float64 reference, per ray
REFERENCE_RAYS = 16  # per pixel (server.quality.tradeoff.AREA_SAMPLES²)
BAKE_TEXEL_MS = 300e-6
MAX_SAMPLES = 4  # llvmpipe's most; the render processes' own figure where they report it

# Refuse above this share of the timeout: the estimate is within 0.58–2.15× of the measured
# time (docs/reliability.md), so an admitted job takes at most 86 % of its timeout; render
# processes share the cores, and load comes and goes.
SAFETY = 0.5
# The calibration render is small (13–172 ms here from load alone): it may move the
# estimate by at most 2× either way.
SPEED_RANGE = (0.5, 2.0)

# Meshes' bounding radius in object space (server/geometry/primitives.py).
_RADIUS = {"sphere": 1.0, "cube": math.sqrt(3.0), "plane": math.sqrt(2.0)}
TEAPOT_RADIUS = 1.04  # measured: its farthest vertex


@dataclass(frozen=True)
class Speed:
    """This deployment's speed: ms here × ``factor`` = ms there."""

    factor: float = 1.0
    processes: int = 1
    max_samples: int = MAX_SAMPLES
    source: str = "constants"

    @classmethod
    def of(cls, pool: Any) -> Speed:
        """From the pool's calibration when it has one (``WorkerPool.calibration``), else the constants."""
        if pool is None:
            return cls()
        processes = max(1, int(getattr(pool, "size", 1) or 1))
        max_samples = int((getattr(pool, "gl_info", None) or {}).get("max_samples") or MAX_SAMPLES)
        cal = getattr(pool, "calibration", None)
        job_ms = cal.get("job_ms") if isinstance(cal, dict) else None
        if not isinstance(job_ms, (int, float)) or not job_ms > 0:
            return cls(1.0, processes, max_samples)
        factor = min(max(job_ms / CALIBRATION_MS, SPEED_RANGE[0]), SPEED_RANGE[1])
        return cls(factor, processes, max_samples, "calibration")


def speed_of(request) -> Speed:
    """The speed of the app serving ``request`` (its pool, if it has started one)."""
    return Speed.of(getattr(request.app.state, "pool", None))


@dataclass
class Cost:
    """An estimate in ms here; ``terms`` by name, ``loc`` (relative to the scene) the field to lower."""

    terms: dict[str, float] = field(default_factory=dict)
    loc: list = field(default_factory=lambda: ["width"])
    describe: str = ""

    @property
    def ms(self) -> float:
        return sum(self.terms.values())

    def __add__(self, other: Cost) -> Cost:
        terms = dict(self.terms)
        for k, v in other.terms.items():
            terms[k] = terms.get(k, 0.0) + v
        worst = other if max(other.terms.values(), default=0) > max(self.terms.values(), default=0) else self
        return Cost(terms, worst.loc, worst.describe)


def triangles(scene, assets=None) -> int:
    """The mesh's triangles: a primitive's from its tessellation, an upload's from its metadata."""
    faces = scene.mesh.face_count
    asset = getattr(scene.mesh, "asset", None)
    if asset is not None and assets is not None:
        try:
            faces = int(assets.meta(asset).get("faces") or 0)
        except ShadeplayError:
            faces = 0  # an unknown id is refused by its own check
    return faces


def _radius(scene, assets=None) -> float | None:
    """The mesh's bounding radius about its origin, or None where it is not known."""
    mesh = scene.mesh
    kind = getattr(mesh, "primitive", None)
    if kind == "torus":
        return mesh.major_radius + mesh.minor_radius
    if kind in _RADIUS:
        return _RADIUS[kind]
    if mesh.asset == "builtin:teapot":
        return TEAPOT_RADIUS
    try:
        lo, hi = assets.meta(mesh.asset)["bounds"]
    except (ShadeplayError, AttributeError, KeyError, TypeError, ValueError):
        return None
    return math.sqrt(sum(max(abs(a), abs(b)) ** 2 for a, b in zip(lo, hi)))


def coverage(scene, assets=None) -> float:
    """The share of the image the mesh's bounding sphere covers, as seen from the eye (1
    when the eye is inside it or the mesh's extent is unknown)."""
    r = _radius(scene, assets)
    if r is None:
        return 1.0
    r *= max(abs(s) for s in scene.model.scale)
    cam = scene.camera
    d = math.dist(cam.eye, scene.model.translate)
    if d <= r * 1.001:
        return 1.0
    half = math.tan(math.radians(cam.fov_y_deg) / 2.0)
    rho = math.tan(math.asin(r / d)) / half  # the disc's radius, in half image heights
    return min(1.0, math.pi * rho * rho / (4.0 * scene.width / scene.height))


def lookups(scene) -> int:
    """Environment lookups per fragment beyond the plain shading (server.shading.features'
    environment mode): Monte Carlo N, GGX's Monte Carlo 2N (specular and diffuse), else 0."""
    env = scene.environment
    if env is None or env.reflect is None or scene.quality.environment != "monte_carlo":
        return 0
    if scene.lighting == "ggx":
        return 2 * scene.quality.environment_samples
    return scene.quality.environment_samples if env.reflect.roughness > 0 else 0


def _mesh_loc(scene) -> list:
    knob = {"sphere": "subdivisions", "plane": "segments", "torus": "major_sections"}.get(getattr(scene.mesh, "primitive", None))
    return ["mesh", knob] if knob else ["mesh", "asset"] if hasattr(scene.mesh, "asset") else ["mesh"]


def render_cost(scene, assets=None, max_samples: int = MAX_SAMPLES) -> Cost:
    """One render of ``scene`` (draw, read back, encode), in ms on the measuring machine."""
    ss = scene.quality.supersample
    rendered = scene.width * scene.height * ss * ss
    samples = min(scene.msaa, max_samples)
    tris = triangles(scene, assets) * (2 if scene.cel is not None and scene.cel.outline is not None else 1)
    e = lookups(scene)
    env = scene.environment
    programs = 1 + (tris > triangles(scene, assets)) + bool(env is not None and env.skybox)
    ibl = scene.lighting == "ggx" and env is not None and env.reflect is not None
    glossy_mip = not ibl and env is not None and env.reflect is not None and env.reflect.roughness > 0 and not e
    terms = {
        "fixed": FIXED_MS * programs,
        "pixels": (PIXEL_MS + (SUPERSAMPLE_MS if ss > 1 else 0.0)) * rendered,
        "msaa": PIXEL_MS * rendered * MSAA_PER_SAMPLE * samples,
        "environment_samples": LOOKUP_MS * rendered * coverage(scene, assets) * e,
        "triangles": TRIANGLE_MS * tris,
        "prefilter": (IBL_MS if ibl else 0.0) + (PREFILTER_MS if _split_sum(scene) else 0.0)
                     + (GLOSSY_MIP_MS if glossy_mip else 0.0),
    }
    worst = max((k for k in terms if k != "fixed"), key=terms.get)
    big = "height" if scene.height > scene.width else "width"
    loc = {
        "pixels": ["quality", "supersample"] if ss > 1 else [big],
        "msaa": ["msaa"] if terms["msaa"] > terms["pixels"] else ["quality", "supersample"] if ss > 1 else [big],
        "environment_samples": ["quality", "environment_samples"],
        "triangles": _mesh_loc(scene),
        "prefilter": ["environment", "reflect"],
    }[worst]
    describe = f"{scene.width}×{scene.height} px"
    if ss > 1:
        describe += f" × supersample {ss}²"
    if samples:
        describe += f", MSAA {samples} samples"
    if e:
        describe += f", {e} environment lookups per fragment"
    describe += f", {triangles(scene, assets)} triangles"
    return Cost(terms, loc, describe)


def _split_sum(scene) -> bool:
    env = scene.environment
    return scene.lighting == "ggx" and env is not None and env.reflect is not None and scene.quality.environment == "prefiltered"


# Each term of an estimate, and the request field that lowers it.
_LOWERS = {
    "pixels": "width/height or quality.supersample", "msaa": "msaa",
    "environment_samples": "quality.environment_samples", "triangles": "the mesh's tessellation",
    "prefilter": 'quality.environment "monte_carlo"', "compare": "width/height", "reference": "scene.width/height",
    "bake": "knobs.bake", "fixed": "the number of scenes",
}


def _breakdown(cost: Cost, factor: float) -> str:
    """The terms worth lowering (a tenth of the total or more), costliest first, in seconds."""
    total = cost.ms or 1.0
    big = sorted((k for k, v in cost.terms.items() if v >= 0.1 * total), key=cost.terms.get, reverse=True)
    return "; ".join(f"{_LOWERS.get(k, k)}: {cost.terms[k] * factor / 1e3:.1f} s" for k in big)


def refuse(cost: Cost, speed: Speed, limit_s: float, setting: str, what: str, prefix: Sequence = (), ms: float | None = None) -> ShadeplayError:
    loc = list(prefix) + list(cost.loc)
    est_s = (cost.ms if ms is None else ms) * speed.factor / 1e3
    path = ".".join(str(p) for p in loc)
    message = (
        f"{path}: {what} is estimated at {est_s:.1f} s on this deployment ({cost.describe}; "
        f"{'speed from its calibration render' if speed.source == 'calibration' else 'speed not calibrated yet'}), over the limit of "
        f"{limit_s * SAFETY:g} s ({SAFETY:.0%} of {setting} = {limit_s:g} s): it could not finish in time. "
        f"Lower what costs most: {_breakdown(cost, speed.factor)}"
    )
    return ShadeplayError("validation_error", message, loc=loc,
                          errors=[{"loc": loc, "message": message, "type": "too_expensive",
                                   "estimate_s": round(est_s, 3), "limit_s": limit_s * SAFETY}])


def admit_scene(scene, settings, speed: Speed, loc_prefix: Sequence = (), assets=None) -> Cost:
    """A single render: refused when it cannot finish within SHADEPLAY_RENDER_TIMEOUT_S."""
    cost = render_cost(scene, assets, speed.max_samples)
    if cost.ms * speed.factor > SAFETY * settings.render_timeout_s * 1e3:
        raise refuse(cost, speed, settings.render_timeout_s, "SHADEPLAY_RENDER_TIMEOUT_S", "the render", loc_prefix)
    return cost


def _admit_total(costs: list[tuple[Sequence, Cost]], settings, speed: Speed, what: str) -> None:
    """The jobs together, spread over the render processes, within the long request timeout."""
    if not costs:
        return
    total = sum(c.ms for _, c in costs) / speed.processes
    if total * speed.factor > SAFETY * settings.long_request_timeout_s * 1e3:
        prefix, worst = max(costs, key=lambda pc: pc[1].ms)
        raise refuse(worst, speed, settings.long_request_timeout_s, "SHADEPLAY_LONG_REQUEST_TIMEOUT_S",
                     f"{what} ({len(costs)} jobs over {speed.processes} render processes)", prefix, total)


def admit_many(scenes: Iterable[tuple[Sequence, Any]], settings, speed: Speed, assets=None) -> None:
    """A batch, ``(loc_prefix, scene)`` each: every scene within the render timeout, all of
    them within the long request timeout."""
    costs = [(prefix, admit_scene(scene, settings, speed, prefix, assets)) for prefix, scene in scenes]
    _admit_total(costs, settings, speed, "the batch")


def pair_cost(reference, submission, assets=None, max_samples: int = MAX_SAMPLES) -> Cost:
    """A graded pair on one render process: the reference render (none for an uploaded image),
    the submission's (none when it is the reference's scene) and the metrics (none then)."""
    renders = [render_cost(s, assets, max_samples) for s in (reference, submission) if s is not None]
    cost = sum(renders[1:], renders[0])
    what = " and ".join(r.describe for r in renders)
    if submission is not None:
        w, h = submission.width, submission.height
        cost = cost + Cost({"compare": COMPARE_MS * w * h}, ["height" if h > w else "width"])
        what += f"; {w}×{h} px compared"
    cost.describe = what
    return cost


def admit_grade(req: dict, settings, speed: Speed, assets=None) -> None:
    """A grade (GradeRequest.request()'s dict, server/quality/requests.py), before anything is queued:
    each pair within one render timeout and, for a synchronous grade, all pairs within the
    long request timeout.  Scenes that do not parse are left to grade() (a failed entry)."""
    ref_spec, costs, seen = req["reference"], [], set()
    for index, base in enumerate(req["scenes"]):
        prefix = ("scenes", index)
        try:
            image = ref_spec.get("image") or (ref_spec.get("images") or [None] * (index + 1))[index]
            ref = None if image else parse_scene(overlay(base, ref_spec), settings, prefix=prefix, assets=assets)
            sub = parse_scene(overlay(base, req["submission"]), settings, prefix=prefix, assets=assets)
        except (ShadeplayError, IndexError, TypeError):
            continue
        key = (image or scene_hash(ref), scene_hash(sub))
        if key in seen:
            continue  # graded once (grade() dedups pairs alike)
        seen.add(key)
        same = ref is not None and key[0] == key[1]
        cost = pair_cost(ref, None if same else sub, assets, speed.max_samples)
        if cost.ms * speed.factor > SAFETY * settings.render_timeout_s * 1e3:
            raise refuse(cost, speed, settings.render_timeout_s, "SHADEPLAY_RENDER_TIMEOUT_S",
                         "grading this scene (its reference and submission rendered and compared on one render process)",
                         prefix)
        costs.append((prefix, cost))
    if not req.get("async"):
        _admit_total(costs, settings, speed, "the grade")


def reference_cost(base) -> Cost:
    """A sweep's float64 reference of its scene ``base``."""
    env = base.environment
    kind = "plain"
    if env is not None and env.reflect is not None:
        kind = "ibl" if base.lighting == "ggx" else "glossy" if env.reflect.roughness > 0 else "plain"
    big = "height" if base.height > base.width else "width"
    return Cost({"reference": REFERENCE_RAY_MS[kind] * REFERENCE_RAYS * base.width * base.height}, ["scene", big],
                f"the float64 reference at {base.width}×{base.height} px × {REFERENCE_RAYS} rays")


def setting_cost(scene, settings: dict, repeats: int, points: int = 1, assets=None,
                 max_samples: int = MAX_SAMPLES) -> Cost:
    """One setting of a sweep: its bake, a warm-up render and ``repeats`` timed ones."""
    one = render_cost(scene, assets, max_samples)
    runs = Cost({k: v * (repeats + 1) for k, v in one.terms.items()}, ["knobs"],
                f"{points} settings × {repeats + 1} renders, the costliest {one.describe}")
    bake = settings.get("bake") or 0
    return runs + Cost({"bake": BAKE_TEXEL_MS * bake * bake}, ["knobs", "bake"], f"bakes of {bake}² texels")


def sweep_cost(plan: dict, parse, assets=None, max_samples: int = MAX_SAMPLES) -> Cost:
    """A checked /v1/tradeoff plan: the reference, then per setting one warm-up render and
    ``repeats`` timed ones (and its bake)."""
    cost = reference_cost(parse(plan["scene"], ("scene",)))
    for point in plan["points"]:
        scene = parse(point["scene"], ("knobs",))
        cost = cost + setting_cost(scene, point["settings"], plan["repeats"], len(plan["points"]), assets, max_samples)
    return cost


def job_estimate_s(job, speed: Speed, assets=None) -> float:
    """Seconds a render process's job (server/protocol.py) should take on this deployment:
    the fair share's weight (server/worker/fair_share.py).  0 for a job without a validated
    scene (Info; the pool's own warm-up scenes, sent as dicts)."""
    if isinstance(job, Render):
        ms = render_cost(job.scene, assets, speed.max_samples).ms if isinstance(job.scene, Scene) else 0.0
    elif isinstance(job, GradePair):
        ref = job.reference.get("scene")
        ms = pair_cost(ref, job.submission, assets, speed.max_samples).ms if (ref or job.submission) else 0.0
    elif isinstance(job, Bake):
        ms = render_cost(job.scene, assets, speed.max_samples).ms + BAKE_TEXEL_MS * job.size * job.size
    elif isinstance(job, TradeoffReference):
        ms = reference_cost(Scene.model_validate(job.plan["scene"])).ms
    elif isinstance(job, TradeoffSetting):
        scene = Scene.model_validate(job.point["scene"])
        ms = setting_cost(scene, job.point["settings"], job.repeats, 1, assets, speed.max_samples).ms
    else:
        ms = 0.0
    return ms * speed.factor / 1e3


def admit_tradeoff(plan: dict, parse, settings, speed: Speed, assets=None) -> None:
    """A sweep runs on one render process: its sum within SHADEPLAY_TRADEOFF_TIMEOUT_S."""
    cost = sweep_cost(plan, parse, assets, speed.max_samples)
    if cost.ms * speed.factor > SAFETY * settings.tradeoff_timeout_s * 1e3:
        raise refuse(cost, speed, settings.tradeoff_timeout_s, "SHADEPLAY_TRADEOFF_TIMEOUT_S", "the sweep")
