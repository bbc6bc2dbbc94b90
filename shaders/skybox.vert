// The lecture's skybox: one screen-covering triangle on the far plane; each corner's
// world direction is inverse(view-projection) applied to it, minus the eye.  With every
// w = 1 the directions interpolate exactly.

uniform mat4 u_inverse_view_projection;
uniform vec3 u_eye;
uniform float u_far_ndc_z;  // 1, or 0 with reversed Z

out vec3 v_direction;

void main() {
    vec2 corners[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    vec2 ndc = corners[gl_VertexID];
    vec4 far_point = u_inverse_view_projection * vec4(ndc, u_far_ndc_z, 1.0);
    v_direction = far_point.xyz / far_point.w - u_eye;
    gl_Position = vec4(ndc, u_far_ndc_z, 1.0);
}
