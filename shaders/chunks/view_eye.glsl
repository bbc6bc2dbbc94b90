// Lighting in eye space: the eye sits at the origin, so V needs no uniform.
vec3 view_direction(vec3 P) {
    return normalize_or(-P, vec3(0.0, 0.0, 1.0));
}
