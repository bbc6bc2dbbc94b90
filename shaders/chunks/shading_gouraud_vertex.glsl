// Gouraud: the lighting equation per vertex; the rasteriser interpolates the colour.
out vec3 v_color;

void main() {
    vec4 P = u_model * vec4(a_position, 1.0);
    v_color = shade(P.xyz, normalize_or(u_normal_matrix * a_normal, vec3(0.0, 0.0, 1.0)), material_albedo());
    gl_Position = u_lighting_to_clip * P;
}
