// Flat: one colour per triangle, lit once at its centre with its geometric normal.
// Every vertex of a triangle carries the same face normal and centre (unindexed mesh).
layout(location = 2) in vec3 a_face_center;

flat out vec3 v_color;

void main() {
    vec3 center = (u_model * vec4(a_face_center, 1.0)).xyz;
    v_color = shade(center, normalize_or(u_normal_matrix * a_normal, vec3(0.0, 0.0, 1.0)), material_albedo());
    gl_Position = u_lighting_to_clip * (u_model * vec4(a_position, 1.0));
}
