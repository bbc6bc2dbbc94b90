// The uber-shader's fragment stage: mesh.frag with every feature behind a runtime branch
// (see uber.vert).  Every sampler is active, so every texture unit must be bound.

layout(location = 0) out vec4 frag_color;

uniform int u_shading;          // 0 flat, 1 gouraud, 2 phong
uniform int u_normal_map_mode;       // 0 none, 1 tangent, 2 object
uniform int u_use_diffuse_map;
uniform int u_environment_mode; // 0 none, 1 mirror, 2 prefiltered, 3 monte_carlo
uniform mat3 u_normal_matrix;   // the object-space normal map's

#include <uber_lighting>

in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_color;
flat in vec3 v_flat_color;
#include <normal_map_tangent_pars>
#include <diffuse_map_pars>
#include <environment_pars>
#define environment_glossy environment_prefiltered
#include <environment_prefiltered_pars>
#undef environment_glossy
#define environment_glossy environment_monte_carlo
#include <environment_monte_carlo_pars>
#undef environment_glossy
vec3 environment_glossy(vec3 R) {
    return u_environment_mode == 2 ? environment_prefiltered(R) : environment_monte_carlo(R);
}

void main() {
    if (u_shading == 0) {
        frag_color = vec4(v_flat_color, 1.0);
        return;
    }
    if (u_shading == 1) {
        frag_color = vec4(v_color, 1.0);
        return;
    }
    vec3 N = normalize_or(v_normal, vec3(0.0, 0.0, 1.0));
    if (u_normal_map_mode == 1) {
#include <normal_map_tangent>
    } else if (u_normal_map_mode == 2) {
#include <normal_map_object>
    }
    vec3 albedo = material_albedo();
    if (u_use_diffuse_map != 0) {
#include <diffuse_map_fragment>
    }
    vec3 color = shade(v_position, N, albedo);
    if (u_environment_mode == 1) {
#include <environment_mirror>
    } else if (u_environment_mode >= 2) {
#include <environment_glossy>
    }
    frag_color = vec4(color, 1.0);
}
