// Cook-Torrance as in Filament: GGX distribution D, height-correlated Smith visibility V,
// Schlick Fresnel F; Lambert diffuse colour / pi.  Times N.L.
#include <pi>
float D_GGX(float n_dot_h, float alpha) {
    float a2 = alpha * alpha;
    float f = (n_dot_h * a2 - n_dot_h) * n_dot_h + 1.0;
    return a2 / (PI * f * f);
}

float V_SmithGGXCorrelated(float n_dot_v, float n_dot_l, float alpha) {
    float a2 = alpha * alpha;
    float ggx_l = n_dot_v * sqrt((n_dot_l - n_dot_l * a2) * n_dot_l + a2);
    float ggx_v = n_dot_l * sqrt((n_dot_v - n_dot_v * a2) * n_dot_v + a2);
    return 0.5 / (ggx_v + ggx_l);
}

vec3 F_Schlick(float v_dot_h, vec3 f0) {
    float m = 1.0 - v_dot_h;
    float m2 = m * m;
    return f0 + (vec3(1.0) - f0) * (m2 * m2 * m);
}

vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    float n_dot_l = dot(N, L);
    if (n_dot_l <= 0.0) return vec3(0.0);
    // Interpolated normals can face slightly away from the eye at the silhouette.
    float n_dot_v = max(dot(N, V), 1e-4);
    vec3 H = normalize_or(L + V, -N);  // L = -V: no half vector, -N stands in (docs/numerics.md)
    float n_dot_h = clamp(dot(N, H), 0.0, 1.0);
    float v_dot_h = clamp(dot(V, H), 0.0, 1.0);
    // albedo is the base colour: metals tint f0 with it, dielectrics scatter it diffusely.
    vec3 f0 = mix(u_material.f0_dielectric, albedo, u_material.f0_metal_weight);
    vec3 diffuse_color = (1.0 - u_material.metallic) * albedo;
    vec3 specular = D_GGX(n_dot_h, u_material.alpha)
                  * V_SmithGGXCorrelated(n_dot_v, n_dot_l, u_material.alpha)
                  * F_Schlick(v_dot_h, f0);
    return (diffuse_color * INV_PI * light_diffuse + specular * light_specular) * n_dot_l;
}
