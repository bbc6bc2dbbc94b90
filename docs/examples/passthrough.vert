#version 410 core
// A vertex shader doing what the built-in one does for Phong shading.

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;

uniform mat4 u_model;            // object -> lighting space
uniform mat3 u_normal_matrix;    // its inverse transpose (3x3), from the CPU
uniform mat4 u_lighting_to_clip;

out vec3 v_position;
out vec3 v_normal;

void main(void)
{
    vec4 P = u_model * vec4(a_position, 1.0);
    v_position = P.xyz;
    v_normal = u_normal_matrix * a_normal;
    gl_Position = u_lighting_to_clip * P;
}
