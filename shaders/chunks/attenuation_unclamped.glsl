// Distance attenuation without SCENE.md's min(..., 1) (conventions.clamp_attenuation false, the
// tutorials' form): f_a = 1 / (c1 + c2 d + c3 d^2), above 1 closer in than where the sum is 1.
float distance_factor(vec3 c, float d) {
    return 1.0 / (c.x + c.y * d + c.z * d * d);
}
#define DISTANCE_FACTOR(light, d) distance_factor(light.attenuation, d)
