// Where GLSL leaves a result undefined, these define it, so no NaN reaches a pixel.

// pow(x, e) for x >= 0.  GLSL's pow is undefined for x = 0, e <= 0; here x^0 = 1
// (the limit of x^e as e -> 0, and what the float64 reference computes).
float pow_safe(float x, float e) {
    if (e == 0.0) return 1.0;
    return x <= 0.0 ? 0.0 : pow(x, e);
}

// normalize(v), or `fallback` when v has no direction (|v| = 0, e.g. L + V with L = -V).
vec3 normalize_or(vec3 v, vec3 fallback) {
    float len2 = dot(v, v);
    return len2 > 0.0 ? v * inversesqrt(len2) : fallback;
}
