// Vertex stage of every built-in mesh program.
// The composer (server/shading/compose.py) puts the #version line and the scene's
// #defines above this file and resolves each #include to a chunk in shaders/chunks/,
// or to nothing when the scene does not need that chunk.

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;

uniform mat4 u_model;            // object -> lighting space (world or eye)
uniform mat3 u_normal_matrix;    // inverse transpose of u_model's 3x3, computed on the CPU
uniform mat4 u_lighting_to_clip; // lighting space -> clip space

#include <lighting_vertex>
#include <shading_vertex>
