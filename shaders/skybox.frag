// The environment behind everything: drawn where the depth buffer still holds the far plane.
in vec3 v_direction;

uniform samplerCube u_environment;

layout(location = 0) out vec4 frag_color;

void main() {
    // Alpha 0: the sky is background, not coverage of the mesh.
    frag_color = vec4(texture(u_environment, v_direction).rgb, 0.0);
}
