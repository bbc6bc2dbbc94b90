"""The float64 ground truth, written without the GLSL or the GPU path's matrices.

It ray-casts the scene through each pixel centre and evaluates SCENE.md's lighting
equation there.  It shares only the scene schema and the primitive meshes' geometry with
the renderer, so a test comparing the two can fail when either is wrong.
"""

from server.reference.render import ReferenceImage, reference_image

__all__ = ["ReferenceImage", "reference_image"]
