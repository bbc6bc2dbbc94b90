// A tangent-space normal map: (r, g, b) = the normal in the (T, B, N) frame.
in vec3 v_tangent;
in vec3 v_bitangent;
uniform sampler2D u_normal_map;
uniform float u_normal_strength;

// 8-bit texels t decode as (255 t - 128) / 127, so (128, 128, 255) is exactly (0, 0, 1).
vec3 decode_normal(vec3 t) {
    return (floor(t * 255.0 + 0.5) - 128.0) / 127.0;
}
