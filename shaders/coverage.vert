// The coverage pass's screen-covering triangle on the far plane (as the skybox's): drawn
// with the depth test "not equal", its fragments are the samples something was drawn on.

uniform float u_far_ndc_z;  // 1, or 0 with reversed Z

void main() {
    vec2 corners[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    gl_Position = vec4(corners[gl_VertexID], u_far_ndc_z, 1.0);
}
