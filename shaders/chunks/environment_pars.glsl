// Environment mapping: the reflected direction looks up the cubemap (world space).
uniform samplerCube u_environment;
uniform mat3 u_lighting_to_world;  // identity when lighting in world space
uniform vec3 u_reflect_tint;
uniform float u_reflect_strength;
#include <environment_mode_pars>
