// Energy-normalised Phong (Lewis 1994): f_r = k_d / pi + k_s (n + 2) / (2 pi) max(R.V, 0)^n,
// times N.L.  Its albedo never exceeds k_d + k_s (docs/models.md).
#include <pi>
uniform float u_specular_normalization;  // (n + 2) / (2 pi), from the CPU in float64

vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    float n_dot_l = dot(N, L);
    if (n_dot_l <= 0.0) return vec3(0.0);
    vec3 R = 2.0 * n_dot_l * N - L;
    float lobe = u_specular_normalization * pow_safe(max(dot(R, V), 0.0), u_material.shininess);
    return (albedo * INV_PI * light_diffuse + u_material.specular * lobe * light_specular) * n_dot_l;
}
