// Unlit: the colour is the albedo itself, k_d times its texture, with no light and no k_a.
// A map from /v1/bake already holds the scene's light (docs/bake.md).
#include <numerics>
#include <material_pars>

vec3 shade(vec3 P, vec3 N, vec3 albedo) {
    return clamp(albedo, 0.0, 1.0);
}
