"""Named materials for ``{"material": {"preset": NAME}}``.

Sources, stated per entry in ``source``:

* "McReynolds & Blythe": the OpenGL material table of *Advanced Graphics Programming
  Techniques Using OpenGL* (SIGGRAPH '99 course notes), the table most OpenGL courses
  reproduce.  Its shininess column is a fraction of 128; it is multiplied out here.
* Aluminium and stainless steel have no entry in that table (the lecture shows them only as
  pictures).  Their k_s is the metal's approximate normal-incidence reflectance, as tabulated
  in *Real-Time Rendering* (4th ed., table 9.2: aluminium ≈ 0.91–0.92; stainless steel taken
  between iron and chromium, ≈ 0.55–0.57), with k_d and k_a chosen by us to look like the
  metal under the Phong model, and n in the lecture's metal range (100–200).
"""

from __future__ import annotations

from typing import TypedDict


class Preset(TypedDict):
    ambient: tuple[float, float, float]
    diffuse: tuple[float, float, float]
    specular: tuple[float, float, float]
    shininess: float
    source: str


_MB = "McReynolds & Blythe, OpenGL material table"
_OURS = "k_s after Real-Time Rendering 4th ed. table 9.2; k_a, k_d and n chosen by shadeplay"

MATERIAL_PRESETS: dict[str, Preset] = {
    "aluminium": {
        "ambient": (0.1, 0.1, 0.1),
        "diffuse": (0.3, 0.3, 0.32),
        "specular": (0.91, 0.92, 0.92),
        "shininess": 100.0,
        "source": _OURS,
    },
    "bronze": {
        "ambient": (0.2125, 0.1275, 0.054),
        "diffuse": (0.714, 0.4284, 0.18144),
        "specular": (0.393548, 0.271906, 0.166721),
        "shininess": 0.2 * 128,
        "source": _MB,
    },
    "chrome": {
        "ambient": (0.25, 0.25, 0.25),
        "diffuse": (0.4, 0.4, 0.4),
        "specular": (0.774597, 0.774597, 0.774597),
        "shininess": 0.6 * 128,
        "source": _MB,
    },
    "stainless_steel": {
        "ambient": (0.08, 0.08, 0.08),
        "diffuse": (0.25, 0.25, 0.26),
        "specular": (0.56, 0.56, 0.57),
        "shininess": 150.0,
        "source": _OURS,
    },
    "gold": {
        "ambient": (0.24725, 0.1995, 0.0745),
        "diffuse": (0.75164, 0.60648, 0.22648),
        "specular": (0.628281, 0.555802, 0.366065),
        "shininess": 0.4 * 128,
        "source": _MB,
    },
    "silver": {
        "ambient": (0.19225, 0.19225, 0.19225),
        "diffuse": (0.50754, 0.50754, 0.50754),
        "specular": (0.508273, 0.508273, 0.508273),
        "shininess": 0.4 * 128,
        "source": _MB,
    },
    "copper": {
        "ambient": (0.19125, 0.0735, 0.0225),
        "diffuse": (0.7038, 0.27048, 0.0828),
        "specular": (0.256777, 0.137622, 0.086014),
        "shininess": 0.1 * 128,
        "source": _MB,
    },
    "brass": {
        "ambient": (0.329412, 0.223529, 0.027451),
        "diffuse": (0.780392, 0.568627, 0.113725),
        "specular": (0.992157, 0.941176, 0.807843),
        "shininess": 0.21794872 * 128,
        "source": _MB,
    },
    # "plastic" and "rubber" are the table's white plastic and black rubber.
    "plastic": {
        "ambient": (0.0, 0.0, 0.0),
        "diffuse": (0.55, 0.55, 0.55),
        "specular": (0.70, 0.70, 0.70),
        "shininess": 0.25 * 128,
        "source": _MB + " (white plastic)",
    },
    "red_plastic": {
        "ambient": (0.0, 0.0, 0.0),
        "diffuse": (0.5, 0.0, 0.0),
        "specular": (0.7, 0.6, 0.6),
        "shininess": 0.25 * 128,
        "source": _MB,
    },
    "rubber": {
        "ambient": (0.02, 0.02, 0.02),
        "diffuse": (0.01, 0.01, 0.01),
        "specular": (0.4, 0.4, 0.4),
        "shininess": 0.078125 * 128,
        "source": _MB + " (black rubber)",
    },
}
