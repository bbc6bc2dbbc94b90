// The uber-shader's vertex stage: mesh.vert with every feature behind a runtime branch.
// Not used to serve renders: it exists for the measured comparison in docs/benchmarks.md
// (bench/uber.py) against the composed programs, which hold only what a scene needs.

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_tangent;
layout(location = 3) in vec2 a_uv;
layout(location = 4) in vec3 a_face_center;

uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_lighting_to_clip;
uniform int u_shading;      // 0 flat, 1 gouraud, 2 phong
uniform int u_normal_map_mode;   // 0 none, 1 tangent, 2 object

#include <uber_lighting>

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec3 v_tangent;
out vec3 v_bitangent;
out vec3 v_color;
flat out vec3 v_flat_color;

void main() {
    vec4 P = u_model * vec4(a_position, 1.0);
    v_position = P.xyz;
    v_normal = u_normal_matrix * a_normal;
    v_uv = a_uv;
    v_tangent = v_bitangent = v_color = v_flat_color = vec3(0.0);
    if (u_normal_map_mode == 1) {
#include <tangent_vertex>
    }
    vec3 N = normalize_or(v_normal, vec3(0.0, 0.0, 1.0));
    if (u_shading == 0) {
        vec3 center = (u_model * vec4(a_face_center, 1.0)).xyz;
        v_flat_color = shade(center, N, material_albedo());
    } else if (u_shading == 1) {
        v_color = shade(P.xyz, N, material_albedo());
    }
    gl_Position = u_lighting_to_clip * P;
}
