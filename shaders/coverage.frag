// Covered: alpha 1 (the colour mask lets only the alpha through), whatever alpha a
// student's fragment stage wrote there.
layout(location = 0) out vec4 frag_color;

void main() {
    frag_color = vec4(1.0);
}
