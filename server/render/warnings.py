"""The warnings a render reports to its user (the API's X-Shadeplay-Warning header, a
render's meta), from what the renderer measured.

Decision: the renderer measures (covered pixels, pixels per triangle, whether
a student's vertex stage ran: ``RenderResult.key.custom_vertex``); the policy of what a
user should be told, and its thresholds, lives here with the render process that reports
it (server/render/dispatch.py: render_job).
"""

from __future__ import annotations

# The lecture: under about this many pixels per triangle the mesh is too complex for the view.
MIN_PIXELS_PER_TRIANGLE = 5.0


def render_warnings(result) -> list[str]:
    """A RenderResult's warnings: nothing drawn, or too many triangles for the view."""
    if result.covered == 0.0:
        # Not a pixels-per-triangle matter: the mesh missed the image altogether.
        return [
            "nothing was drawn: check gl_Position" if result.key.custom_vertex is not None
            else "nothing was drawn: the mesh is outside the camera's view"
        ]
    ppt = result.pixels_per_triangle
    if ppt < MIN_PIXELS_PER_TRIANGLE:
        return [
            f"{ppt:.2f} pixels per triangle, under {MIN_PIXELS_PER_TRIANGLE:g}: the mesh is more "
            "complex than this view can show (fewer triangles would look the same)"
        ]
    return []
