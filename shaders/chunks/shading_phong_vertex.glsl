// Phong shading: pass position and normal on; lighting happens per fragment.
out vec3 v_position;
out vec3 v_normal;
#include <uv_pars_vertex>
#include <tangent_pars_vertex>

void main() {
    vec4 P = u_model * vec4(a_position, 1.0);
    v_position = P.xyz;
    v_normal = u_normal_matrix * a_normal;
#include <uv_vertex>
#include <tangent_vertex>
    gl_Position = u_lighting_to_clip * P;
}
