// Distance falloff in one form for every point and spot light of a scene where one of them has
// a windowed (Filament) or decay (three.js) falloff (docs/models.md, "Light falloff"):
//   f_a = w(d)^2 / max(c1 + c2 d + c3 d^k, e),   w(d) = clamp(1 - (d / range)^4, 0, 1),
// with per light, from the CPU, c = (c1, c2, c3) and falloff = (1/range, k, e):
//   the lecture's form:  its own c, (0, 2, 1) -- min(1/x, 1) = 1/max(x, 1) -- or (0, 2, 0)
//                        without the clamp (conventions.clamp_attenuation false);
//   windowed, range r:   c = (0, 0, 1), (1/r, 2, 1e-4)            (Filament's punctual lights);
//   decay:               c = (0, 0, 1), (1/distance or 0, decay, 0.01)   (three.js's lights).
float distance_factor(vec3 c, vec3 f, float d) {
    float q = d * f.x;
    q *= q;
    float w = clamp(1.0 - q * q, 0.0, 1.0);
    float dk = f.y == 2.0 ? d * d : pow_safe(d, f.y);
    return w * w / max(c.x + c.y * d + c.z * dk, f.z);
}
#define DISTANCE_FACTOR(light, d) distance_factor(light.attenuation, light.falloff, d)
