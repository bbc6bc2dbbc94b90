#version 410 core
// Student mistake: normals transformed by the model(-view) matrix instead of its inverse transpose.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;
uniform mat4 u_lighting_to_clip;
out vec3 v_position;
out vec3 v_normal;
void main(void)
{
    vec4 P = u_model * vec4(a_position, 1.0);
    v_position = P.xyz;
    v_normal = mat3(u_model) * a_normal;
    gl_Position = u_lighting_to_clip * P;
}
