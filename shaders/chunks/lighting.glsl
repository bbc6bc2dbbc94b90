// The lighting equation of SCENE.md, for the lights this scene has:
// I = sum_i [ k_a I_a,i + f_spot,i f_a,i (k_d I_d,i diffuse_i + k_s I_s,i spec_i) ], clamped.
#include <numerics>
#include <material_pars>
#include <view>
#include <reflection>
#include <attenuation>
#include <light_directional_pars>
#include <light_point_pars>
#include <light_spot_pars>

// P and N in lighting space; N has unit length.
vec3 shade(vec3 P, vec3 N) {
    vec3 V = view_direction(P);
    vec3 I = vec3(0.0);
#include <light_directional>
#include <light_point>
#include <light_spot>
    return clamp(I, 0.0, 1.0);
}
