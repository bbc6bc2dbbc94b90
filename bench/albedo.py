"""The albedo table and plot of docs/models.md (white furnace, float64).

    .venv/bin/python -m pip install matplotlib   # docs extra: pip install -e '.[docs]'
    .venv/bin/python bench/albedo.py             # prints the table, writes docs/albedo.png
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from server.reference.energy import albedo  # noqa: E402
from server.scene.schema import Material  # noqa: E402

CASES = [
    ("lambert (lecture, k_d = 1)", "lambert", Material(), dict(k_d=1, k_s=0)),
    ("phong (lecture), n = 10", "phong", Material(shininess=10), {}),
    ("blinn_phong (lecture), n = 10", "blinn_phong", Material(shininess=10), {}),
    ("normalized_phong, n = 10", "normalized_phong", Material(shininess=10), {}),
    ("normalized_phong, n = 100", "normalized_phong", Material(shininess=100), {}),
    ("normalized_blinn_phong, n = 10", "normalized_blinn_phong", Material(shininess=10), {}),
    ("normalized_blinn_phong, n = 100", "normalized_blinn_phong", Material(shininess=100), {}),
    ("Lambert σ/π, σ = 1", "normalized_phong", Material(), dict(k_d=1, k_s=0)),
    ("ggx, roughness 0.2 (F = 1)", "ggx", Material(roughness=0.2), {}),
    ("ggx, roughness 0.5 (F = 1)", "ggx", Material(roughness=0.5), {}),
    ("ggx, roughness 1.0 (F = 1)", "ggx", Material(roughness=1.0), {}),
]
TABLE_ANGLES = (0, 30, 60, 75, 85)


def main() -> None:
    print("| model | " + " | ".join(f"θ_v = {a}°" for a in TABLE_ANGLES) + " |")
    print("|---|" + "---:|" * len(TABLE_ANGLES))
    curves = {}
    angles = np.linspace(0, 88, 45)
    for label, lighting, material, kw in CASES:
        row = [albedo(lighting, material, a, **kw) for a in TABLE_ANGLES]
        print(f"| {label} | " + " | ".join(f"{x:.3f}" for x in row) + " |")
        curves[label] = [albedo(lighting, material, a, n_theta=512, n_phi=256, **kw) for a in angles]
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("(matplotlib not installed: no plot)")
        return
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    for label, ys in curves.items():
        style = "--" if "lecture" in label else "-"
        ax.plot(angles, ys, style, label=label)
    ax.axhline(1.0, color="black", linewidth=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("view angle θ_v from the normal (degrees)")
    ax.set_ylabel("hemispherical albedo ∫ f_r cos θ dω")
    ax.set_title("White furnace: the lecture's models (dashed) create energy; the normalised ones do not")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "albedo.png")
    print("wrote docs/albedo.png")


if __name__ == "__main__":
    main()
