// Border detection by an inverted hull (the cel model's outline): the mesh's back faces,
// each vertex pushed out along its normal's direction on screen by a width in pixels,
// drawn before the lit mesh so that only the rim beyond the silhouette stays visible.
// Pushing in screen space keeps the width in pixels at any resolution and distance.

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;

uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_lighting_to_clip;
uniform vec2 u_viewport;          // pixels
uniform float u_outline_width_px;

void main() {
    vec3 P = (u_model * vec4(a_position, 1.0)).xyz;
    vec3 N = u_normal_matrix * a_normal;
    vec4 clip = u_lighting_to_clip * vec4(P, 1.0);
    // The normal's direction on screen: project a point a short way along it.
    float len = length(N);
    vec4 ahead = u_lighting_to_clip * vec4(P + N * (1e-3 * abs(clip.w) / max(len, 1e-20)), 1.0);
    vec2 dir = ahead.xy / ahead.w - clip.xy / clip.w;
    float dlen = length(dir);
    vec2 offset = dlen > 0.0 ? dir / dlen : vec2(0.0);
    // NDC spans 2 across the viewport: one pixel is 2 / size.
    clip.xy += offset * (2.0 * u_outline_width_px / u_viewport) * clip.w;
    gl_Position = clip;
}
