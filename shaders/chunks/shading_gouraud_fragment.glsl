in vec3 v_color;

void main() {
    frag_color = vec4(v_color, 1.0);
}
