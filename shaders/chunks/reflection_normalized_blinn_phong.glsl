// Energy-normalised Blinn-Phong: f_r = k_d / pi + k_s c_n max(N.H, 0)^n, times N.L, with the
// exact factor c_n = (n + 2)(n + 4) / (8 pi (2^(-n/2) + n)) (Giesen 2009), not the
// approximation (n + 8) / (8 pi), which overshoots albedo 1 at small n (docs/models.md).
#include <pi>
uniform float u_specular_normalization;  // c_n, from the CPU in float64

vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    float n_dot_l = dot(N, L);
    if (n_dot_l <= 0.0) return vec3(0.0);
    vec3 H = normalize_or(L + V, -N);  // L = -V: no half vector, -N stands in (docs/numerics.md)
    float lobe = u_specular_normalization * pow_safe(max(dot(N, H), 0.0), u_material.shininess);
    return (albedo * INV_PI * light_diffuse + u_material.specular * lobe * light_specular) * n_dot_l;
}
