// A light at infinite distance, like the sun: L is the same everywhere.
struct DirectionalLight {
    vec3 to_light;   // L = -normalize(direction), computed on the CPU
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
};
uniform DirectionalLight u_directional[NUM_DIRECTIONAL_LIGHTS];
