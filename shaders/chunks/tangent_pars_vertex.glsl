#include <numerics>
// Per-vertex tangent from the CPU: xyz along +u, w = +-1 the handedness of (T, B, N).
layout(location = 2) in vec4 a_tangent;
out vec3 v_tangent;
out vec3 v_bitangent;
