"""Admission by cost (server/admission.py): the estimate's arithmetic, that it grows with
every term, that the calibration scales it, and that ordinary scenes pass while work that
cannot finish within its timeout is refused with the field and the limit."""

from __future__ import annotations

import itertools
import math

import pytest

from server import admission as adm
from server.admission import (
    Speed,
    admit_grade,
    admit_many,
    admit_scene,
    admit_tradeoff,
    render_cost,
)
from server.config import Settings
from server.errors import ShadeplayError
from server.quality.requests import TradeoffRequest, parse
from server.scene.parse import parse_scene
from tests.grading_corpus import CASES, STANDARD_SCENES

SETTINGS = Settings()
GGX_MC = {"lighting": "ggx", "environment": {"cubemap": "builtin:sky", "reflect": {}},
          "quality": {"environment": "monte_carlo", "environment_samples": 64}}


def scene(**fields):
    return parse_scene(fields, SETTINGS)


def ms(**fields) -> float:
    return render_cost(scene(**fields)).ms


class _Meta:
    """The one part of Assets the estimate reads: an uploaded mesh's metadata."""

    def __init__(self, faces: int, bounds=([-1, -1, -1], [1, 1, 1])) -> None:
        self.faces, self.bounds = faces, bounds

    def meta(self, asset_id: str) -> dict:
        return {"id": asset_id, "kind": "mesh", "faces": self.faces, "has_uvs": True, "bounds": self.bounds}


class _Pool:
    def __init__(self, calibration, size: int = 2, max_samples: int = 4) -> None:
        self.calibration, self.size, self.gl_info = calibration, size, {"max_samples": max_samples}


def test_the_default_scene_costs_exactly_its_terms():
    """512², MSAA 4, the icosphere of subdivision 5 (20 · 4⁵ = 20480 triangles), one program."""
    c = render_cost(scene())
    pixels = 512 * 512
    assert c.terms["fixed"] == adm.FIXED_MS
    assert c.terms["pixels"] == pytest.approx(adm.PIXEL_MS * pixels)
    assert c.terms["msaa"] == pytest.approx(adm.PIXEL_MS * pixels * adm.MSAA_PER_SAMPLE * 4)
    assert c.terms["triangles"] == pytest.approx(adm.TRIANGLE_MS * 20480)
    assert c.terms["environment_samples"] == 0 and c.terms["prefilter"] == 0
    expected = 100.0 + 100e-6 * 262144 * (1 + 0.3 * 4) + 2e-3 * 20480  # 198.63168 ms
    assert c.ms == pytest.approx(expected) and c.ms == pytest.approx(198.63168)


def test_monte_carlo_lookups_are_counted_on_the_covered_fragments():
    """GGX's Monte Carlo reads 2N directions a fragment; the default camera sees the unit
    sphere's bounding disc over π·ρ²/4 of the image, ρ = tan(asin(1/3))/tan(22.5°)."""
    c = render_cost(scene(width=256, height=256, **GGX_MC))
    rho = math.tan(math.asin(1 / 3)) / math.tan(math.radians(22.5))
    share = math.pi * rho * rho / 4
    assert adm.coverage(scene()) == pytest.approx(share) and 0.5 < share < 0.6
    assert c.terms["environment_samples"] == pytest.approx(adm.LOOKUP_MS * 256 * 256 * share * 128)
    assert c.terms["prefilter"] == adm.IBL_MS  # Monte Carlo needs no prefiltered levels
    split = render_cost(scene(width=256, height=256, lighting="ggx", environment=GGX_MC["environment"]))
    assert split.terms["prefilter"] == adm.IBL_MS + adm.PREFILTER_MS and split.terms["environment_samples"] == 0


@pytest.mark.parametrize("knob, values", [
    ("width", [16, 256, 1024, 4096]),
    ("height", [16, 256, 1024, 4096]),
    ("msaa", [0, 2, 4]),
    ("supersample", [1, 2, 3, 4]),
    ("subdivisions", [0, 3, 5, 7]),
    ("torus", [8, 64, 512, 1000]),
    ("environment_samples", [1, 16, 256, 1024]),
    ("outline", [False, True]),
    ("uploaded faces", [12, 10_000, 1_000_000]),
    ("camera distance", [30.0, 10.0, 3.0]),
])
def test_the_estimate_grows_with_every_term(knob, values):
    def cost(v) -> float:
        if knob in ("width", "height", "msaa"):
            return ms(**{knob: v})
        if knob == "supersample":
            return ms(quality={"supersample": v})
        if knob == "subdivisions":
            return ms(mesh={"subdivisions": v})
        if knob == "torus":
            return ms(mesh={"primitive": "torus", "major_sections": v, "minor_sections": v})
        if knob == "environment_samples":
            return ms(**dict(GGX_MC, quality={"environment": "monte_carlo", "environment_samples": v}))
        if knob == "outline":
            return ms(lighting="cel", cel={"outline": {}} if v else {})
        if knob == "uploaded faces":
            s = parse_scene({"mesh": {"asset": "sha256:" + "0" * 64}}, SETTINGS)
            return render_cost(s, _Meta(v)).ms
        return ms(camera={"eye": [0, 0, v]}, **GGX_MC)

    costs = [cost(v) for v in values]
    assert all(a < b for a, b in itertools.pairwise(costs)), costs


def test_msaa_beyond_the_gl_maximum_costs_what_is_used():
    """llvmpipe renders msaa 8 with its most, 4 samples: the same cost; a GL with 8 costs more."""
    s8 = scene(msaa=8)
    assert render_cost(s8, max_samples=4).ms == pytest.approx(ms(msaa=4))
    assert render_cost(s8, max_samples=8).ms > ms(msaa=4)


def test_the_calibration_scales_the_estimate():
    assert Speed.of(None) == Speed()
    assert Speed.of(_Pool(None)).source == "constants" and Speed.of(_Pool(None)).factor == 1.0
    assert Speed.of(_Pool({"pixels": 65536})).source == "constants"  # no job_ms: no calibration
    twice = Speed.of(_Pool({"pixels": 65536, "job_ms": 2 * adm.CALIBRATION_MS}, size=3))
    assert (twice.factor, twice.processes, twice.source) == (2.0, 3, "calibration")
    # A calibration far off the measuring machine is clamped, not trusted.
    assert Speed.of(_Pool({"job_ms": 1e-9})).factor == adm.SPEED_RANGE[0]
    assert Speed.of(_Pool({"job_ms": 1e9})).factor == adm.SPEED_RANGE[1]
    # A scene admitted at this machine's speed is refused on one twice as slow.
    s = scene(width=4096, height=4096)
    budget_ms = adm.SAFETY * SETTINGS.render_timeout_s * 1e3
    assert render_cost(s).ms < budget_ms < 2 * render_cost(s).ms
    admit_scene(s, SETTINGS, Speed())
    with pytest.raises(ShadeplayError) as exc:
        admit_scene(s, SETTINGS, Speed.of(_Pool({"job_ms": 2 * adm.CALIBRATION_MS})))
    assert f"estimated at {2 * render_cost(s).ms / 1e3:.1f} s" in exc.value.message
    assert "speed from its calibration render" in exc.value.message


def test_a_refusal_names_the_costliest_field_the_estimate_and_the_limit():
    s = scene(width=4096, height=4096, msaa=8, quality={"supersample": 2})
    with pytest.raises(ShadeplayError) as exc:
        admit_scene(s, SETTINGS, Speed(), ("scenes", 3))
    e = exc.value
    assert (e.status, e.type, e.loc) == (422, "validation_error", ["scenes", 3, "quality", "supersample"])
    assert e.errors[0]["type"] == "too_expensive" and e.errors[0]["loc"] == e.loc
    assert e.errors[0]["limit_s"] == 5.0 and e.errors[0]["estimate_s"] == pytest.approx(render_cost(s).ms / 1e3, abs=1e-3)
    assert "over the limit of 5 s (50% of SHADEPLAY_RENDER_TIMEOUT_S = 10 s)" in e.message
    assert "width/height or quality.supersample" in e.message and "msaa" in e.message
    # Monte Carlo samples name their own field; a huge mesh its tessellation.
    with pytest.raises(ShadeplayError) as exc:
        admit_scene(scene(**dict(GGX_MC, quality={"environment": "monte_carlo", "environment_samples": 1024})), SETTINGS, Speed())
    assert exc.value.loc == ["quality", "environment_samples"]
    with pytest.raises(ShadeplayError) as exc:
        admit_scene(scene(mesh={"primitive": "torus", "major_sections": 1000, "minor_sections": 1000}, lighting="cel",
                          cel={"outline": {}}), SETTINGS, Speed.of(_Pool({"job_ms": 2 * adm.CALIBRATION_MS})))
    assert exc.value.loc == ["mesh", "major_sections"]


# The heaviest scenes the suite renders through the service or in process (tests/gpu):
# none of them may be refused here.
ORDINARY = [
    {},
    {"width": 999},
    {"width": 4096, "height": 4096, "msaa": 0},
    {"width": 4096, "height": 4096},
    {"width": 128, "height": 128, "mesh": {"subdivisions": 7}},  # tests/gpu/test_quality.py
    {"mesh": {"subdivisions": 7}},  # tests/gpu/test_extremes.py
    {"width": 80, "height": 80, "msaa": 0, "lights": [], **dict(GGX_MC, quality={
        "environment": "monte_carlo", "environment_samples": 256, "precision": "rgba32f"})},  # tests/gpu/test_ibl.py
    {"width": 256, "height": 256, **GGX_MC},
    {"mesh": {"primitive": "torus", "major_sections": 1000, "minor_sections": 1000}},
    {"mesh": {"primitive": "plane", "segments": 512}, "camera": {"eye": [0, 0, 1]}},
    {"width": 1024, "height": 1024, "quality": {"supersample": 2}},
    {"lighting": "cel", "cel": {"outline": {}}, "environment": {"cubemap": "builtin:sky", "reflect": {"roughness": 0.3}}},
]


@pytest.mark.parametrize("fields", ORDINARY)
def test_ordinary_scenes_are_admitted(fields):
    admit_scene(parse_scene(fields, SETTINGS), SETTINGS, Speed())


def test_the_grading_corpus_and_a_batch_of_ordinary_scenes_are_admitted():
    for submission, reference, _ in CASES.values():
        admit_grade({"submission": submission, "reference": reference, "scenes": STANDARD_SCENES}, SETTINGS, Speed())
    admit_many([(("scenes", i), parse_scene(f, SETTINGS)) for i, f in enumerate(ORDINARY)], SETTINGS, Speed())


def test_a_grade_of_large_scenes_is_refused_at_its_first_costly_scene():
    """A pair renders two scenes and compares them on one render process within one render
    timeout: at 2048² the metrics alone take 4.2 M × 4 µs = 16.8 s here."""
    req = {"submission": {"lighting": "phong"}, "reference": {}, "scenes": [{}, {"width": 2048, "height": 2048}]}
    with pytest.raises(ShadeplayError) as exc:
        admit_grade(req, SETTINGS, Speed())
    assert exc.value.loc == ["scenes", 1, "width"] and "SHADEPLAY_RENDER_TIMEOUT_S" in exc.value.message
    # The same scene as its own reference is rendered once and never compared: admitted.
    admit_grade(dict(req, submission={}), SETTINGS, Speed())
    # A scene that does not parse is left to the grade (a failed entry), not refused here.
    admit_grade(dict(req, scenes=[{"width": 0}]), SETTINGS, Speed())


def test_many_jobs_are_refused_against_the_long_request_timeout():
    """With a 150 s budget (75 s after the safety factor), 64 scenes of 2.8 s on one render
    process do not fit; on four processes they do."""
    settings = Settings(long_request_timeout_s=150, tradeoff_timeout_s=100)
    s = parse_scene({"width": 4096, "height": 3000}, settings)
    scenes = [(("scenes", i), s) for i in range(64)]
    total_s = 64 * render_cost(s).ms / 1e3
    assert total_s > adm.SAFETY * settings.long_request_timeout_s > total_s / 4
    with pytest.raises(ShadeplayError) as exc:
        admit_many(scenes, settings, Speed(processes=1))
    assert exc.value.loc[:2] == ["scenes", 0] and "SHADEPLAY_LONG_REQUEST_TIMEOUT_S = 150 s" in exc.value.message
    admit_many(scenes, settings, Speed(processes=4))
    # 32 different 1024² pairs (4.9 s each) do not fit either; an async grade has no request
    # to answer in time: only each pair counts.
    grade = {"submission": {"lighting": "phong"}, "reference": {},
             "scenes": [{"width": 1024, "height": 1024, "background": [0.0, 0.0, i / 32]} for i in range(32)]}
    with pytest.raises(ShadeplayError):
        admit_grade(grade, settings, Speed(processes=1))
    admit_grade(dict(grade, **{"async": True}), settings, Speed(processes=1))


def test_a_sweep_is_the_sum_of_its_renders_and_its_reference():
    parse_point = lambda d, prefix=(): parse_scene(d, SETTINGS, prefix=prefix)
    small = parse(TradeoffRequest, {"scene": {"width": 64, "height": 64}, "repeats": 2, "knobs": {"msaa": [0, 4]}},
                  SETTINGS).plan
    cost = adm.sweep_cost(small, parse_point)
    runs = sum(render_cost(parse_point(p["scene"])).ms * 3 for p in small["points"])
    assert cost.ms == pytest.approx(runs + adm.REFERENCE_RAY_MS["plain"] * 16 * 64 * 64)
    admit_tradeoff(small, parse_point, SETTINGS, Speed())
    # The lecture's glossy lobe in the float64 reference: 256² × 16 rays × 0.5 ms = 524 s.
    glossy = {"width": 256, "height": 256, "lights": [],
              "environment": {"cubemap": "builtin:sky", "skybox": False, "reflect": {"roughness": 0.5}}}
    plan = parse(TradeoffRequest, {"scene": glossy, "repeats": 1, "knobs": {"environment": ["prefiltered"]}}, SETTINGS).plan
    with pytest.raises(ShadeplayError) as exc:
        admit_tradeoff(plan, parse_point, SETTINGS, Speed())
    assert exc.value.loc == ["scene", "width"] and "SHADEPLAY_TRADEOFF_TIMEOUT_S = 300 s" in exc.value.message
