// Lambert: the diffuse term alone, k_d * I_d * max(N.L, 0).
vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    return albedo * light_diffuse * max(dot(N, L), 0.0);
}
