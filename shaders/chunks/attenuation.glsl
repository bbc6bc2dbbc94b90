// Distance attenuation f_a = min(1 / (c1 + c2 d + c3 d^2), 1), c = (c1, c2, c3).
// The scene schema rejects c1 = c2 = c3 = 0 and negative constants, so the sum is > 0 for d > 0.
float distance_factor(vec3 c, float d) {
    return min(1.0 / (c.x + c.y * d + c.z * d * d), 1.0);
}
#define DISTANCE_FACTOR(light, d) distance_factor(light.attenuation, d)
