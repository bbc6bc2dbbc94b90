// An object-space normal map: (r, g, b) = the normal in the mesh's own coordinates.
uniform sampler2D u_normal_map;
uniform mat3 u_normal_matrix;     // the vertex stage's, to bring the map's normal into lighting space
uniform float u_normal_strength;  // 0: the mesh's normal, 1: the map's

vec3 decode_normal(vec3 t) {
    return (floor(t * 255.0 + 0.5) - 128.0) / 127.0;
}
