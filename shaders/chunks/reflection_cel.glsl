// The lecture's quantised lighting: tc = pow(max(N.L, 0), exponent) looks up the table,
// optionally times the gradient enhancement tc * 0.8 + 0.2.  No specular term.
vec3 reflect_direct(vec3 N, vec3 L, vec3 V, vec3 albedo, vec3 light_diffuse, vec3 light_specular) {
    float tc = pow_safe(max(dot(N, L), 0.0), u_toon_exponent);
    vec3 color = texture(u_toon_lut, vec2(tc, 0.5)).rgb;
#ifdef CEL_GRADIENT
    color *= tc * 0.8 + 0.2;
#endif
    return color * light_diffuse;
}
