in vec3 v_position;
in vec3 v_normal;

void main() {
    // The interpolated normal is shorter than 1 between vertices: renormalise it.
    vec3 N = normalize_or(v_normal, vec3(0.0, 0.0, 1.0));
    frag_color = vec4(shade(v_position, N), 1.0);
}
