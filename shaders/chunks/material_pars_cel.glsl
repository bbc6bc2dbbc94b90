// Cel shading: the colour comes from a table indexed by the quantised diffuse term.
struct Material {
    vec3 ambient;
};
uniform Material u_material;

// The lecture's 1D colour table, as an N x 1 texture: nearest filtering, clamp to edge.
uniform sampler2D u_toon_lut;
uniform float u_toon_exponent;

vec3 material_albedo() {
    return vec3(0.0);  // the colour table replaces k_d
}
