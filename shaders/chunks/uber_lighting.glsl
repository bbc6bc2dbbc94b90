// The uber-shader's lighting (shaders/uber.*): every reflection model, light type and
// lighting space compiled in, chosen per draw by int uniforms.  It reuses the real chunks,
// each model's reflect_direct() renamed by a macro, so it computes what the composed
// programs compute; only the choosing moves from the composer to runtime branches.
#include <numerics>
#include <pi>

// The union of the three material structs (material_pars_phong, _cel and _ggx).
struct Material {
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
    float shininess;
    vec3 base_color;
    float metallic;
    vec3 f0_dielectric;
    float f0_metal_weight;
    float alpha;
};
uniform Material u_material;
uniform sampler2D u_toon_lut;
uniform float u_toon_exponent;

// 0 lambert, 1 phong, 2 blinn_phong, 3 normalized_phong, 4 normalized_blinn_phong, 5 cel, 6 ggx,
// 7 unlit
uniform int u_lighting;
uniform int u_cel_gradient;
uniform int u_space_eye;
uniform int u_num_directional_lights;
uniform int u_num_point_lights;
uniform int u_num_spot_lights;

vec3 material_albedo() {
    return u_lighting == 6 ? u_material.base_color : (u_lighting == 5 ? vec3(0.0) : u_material.diffuse);
}

#define view_direction view_direction_world
#include <view_world>
#undef view_direction
#define view_direction view_direction_eye
#include <view_eye>
#undef view_direction
vec3 view_direction(vec3 P) {
    return u_space_eye != 0 ? view_direction_eye(P) : view_direction_world(P);
}

#define reflect_direct reflect_lambert
#include <reflection_lambert>
#undef reflect_direct
#define reflect_direct reflect_phong
#include <reflection_phong>
#undef reflect_direct
#define reflect_direct reflect_blinn_phong
#include <reflection_blinn_phong>
#undef reflect_direct
#define reflect_direct reflect_normalized_phong
#include <reflection_normalized_phong>
#undef reflect_direct
// Both normalised chunks declare u_specular_normalization: the second gets its own name
// (the renderer writes the same value to both).
#define u_specular_normalization u_specular_normalization_blinn
#define reflect_direct reflect_normalized_blinn_phong
#include <reflection_normalized_blinn_phong>
#undef reflect_direct
#undef u_specular_normalization
#define reflect_direct reflect_ggx
#include <reflection_ggx>
#undef reflect_direct

// reflection_cel.glsl chooses the gradient with #ifdef; here it is a uniform.
vec3 reflect_cel(vec3 N, vec3 L, vec3 light_diffuse) {
    float tc = pow_safe(max(dot(N, L), 0.0), u_toon_exponent);
    vec3 color = texture(u_toon_lut, vec2(tc, 0.5)).rgb;
    if (u_cel_gradient != 0) color *= tc * 0.8 + 0.2;
    return color * light_diffuse;
}

vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    switch (u_lighting) {
    case 0: return reflect_lambert(N, L, V, albedo, light_diffuse, light_specular);
    case 1: return reflect_phong(N, L, V, albedo, light_diffuse, light_specular);
    case 2: return reflect_blinn_phong(N, L, V, albedo, light_diffuse, light_specular);
    case 3: return reflect_normalized_phong(N, L, V, albedo, light_diffuse, light_specular);
    case 4: return reflect_normalized_blinn_phong(N, L, V, albedo, light_diffuse, light_specular);
    case 5: return reflect_cel(N, L, light_diffuse);
    default: return reflect_ggx(N, L, V, albedo, light_diffuse, light_specular);
    }
}

// Attenuation always runs: c = (1, 0, 0) gives f_a = 1.
#include <attenuation>
// The arrays are sized for the schema's most lights (UberKey's defines); the loops then
// run to the scene's counts, which are uniforms.
#include <light_directional_pars>
#include <light_point_pars>
#include <light_spot_pars>
#undef NUM_DIRECTIONAL_LIGHTS
#undef NUM_POINT_LIGHTS
#undef NUM_SPOT_LIGHTS
#define NUM_DIRECTIONAL_LIGHTS u_num_directional_lights
#define NUM_POINT_LIGHTS u_num_point_lights
#define NUM_SPOT_LIGHTS u_num_spot_lights

vec3 shade(vec3 P, vec3 N, vec3 albedo) {
    if (u_lighting == 7) return clamp(albedo, 0.0, 1.0);
    vec3 V = view_direction(P);
    vec3 I = vec3(0.0);
#include <light_directional>
#include <light_point>
#include <light_spot>
    return clamp(I, 0.0, 1.0);
}
