// Baking (/v1/bake): position and normal pass on as in Phong shading, but each vertex is
// placed at its UV coordinates, so the fragments are the texels of the map and each is
// lit by mesh.frag's per-fragment path.  UVs beyond [0, 1) are wrapped as a repeating
// texture reads them: instance i draws the mesh shifted by the i-th UV tile.
out vec3 v_position;
out vec3 v_normal;
#include <uv_pars_vertex>
#include <tangent_pars_vertex>
uniform vec2 u_uv_origin;   // the lowest tile the UVs reach (floor of their minimum)
uniform int u_uv_tiles_x;   // tiles across u

void main() {
    vec4 P = u_model * vec4(a_position, 1.0);
    v_position = P.xyz;
    v_normal = u_normal_matrix * a_normal;
#include <uv_vertex>
#include <tangent_vertex>
    vec2 tile = u_uv_origin + vec2(gl_InstanceID % u_uv_tiles_x, gl_InstanceID / u_uv_tiles_x);
    gl_Position = vec4((a_uv - tile) * 2.0 - 1.0, 0.0, 1.0);
}
