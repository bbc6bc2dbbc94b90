// The GLSL unit-test harness: the real chunks, called once per pixel on inputs read from
// float textures (one texel per case), the result written to a float32 target.  The
// function under test is chosen by the HARNESS_* define; the chunks are the ones a scene
// with this lighting model, one spot light and attenuation would get.
layout(location = 0) out vec4 result;

uniform sampler2D u_case_a;
uniform sampler2D u_case_b;
uniform sampler2D u_case_c;

#include <numerics>
#include <material_pars>
#include <reflection>
#include <attenuation>
#include <light_spot_pars>

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(u_case_a, p, 0);
    vec4 b = texelFetch(u_case_b, p, 0);
    vec4 c = texelFetch(u_case_c, p, 0);
#if defined(HARNESS_REFLECT)
    // a: N, b: L, c: V; white light.
    result = vec4(reflect_direct(a.xyz, b.xyz, c.xyz, material_albedo(), vec3(1.0), vec3(1.0)), 1.0);
#elif defined(HARNESS_DISTANCE_FACTOR)
    // a: (c1, c2, c3), b.x: d.
    result = vec4(distance_factor(a.xyz, b.x), 0.0, 0.0, 1.0);
#elif defined(HARNESS_SPOT)
    // a: L (towards the light); the cone is u_spot[0].
    result = vec4(spot_factor(u_spot[0], a.xyz), 0.0, 0.0, 1.0);
#elif defined(HARNESS_NUMERICS)
    // a.xy: pow_safe(x, e); b.xyz: normalize_or(v, +z).
    result = vec4(pow_safe(a.x, a.y), normalize_or(b.xyz, vec3(0.0, 0.0, 1.0)));
#endif
}
