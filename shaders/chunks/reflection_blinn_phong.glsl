// Blinn-Phong: diffuse + k_s * I_s * max(N.H, 0)^n with the half vector H = normalize(L + V).
// No highlight where N.L <= 0.  H is undefined for L = -V (which, lit, means V is below the
// surface): -N stands in, so N.H = -1 and there is no highlight (docs/numerics.md).
vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    float n_dot_l = dot(N, L);
    vec3 color = albedo * light_diffuse * max(n_dot_l, 0.0);
    if (n_dot_l > 0.0) {
        vec3 H = normalize_or(L + V, -N);
        color += u_material.specular * light_specular
               * pow_safe(max(dot(N, H), 0.0), u_material.shininess);
    }
    return color;
}
