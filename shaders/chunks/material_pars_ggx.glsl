// Filament's metallic-roughness material: base colour (k_d), metallic, and f0, set on the
// CPU (float64) so that f0 = mix(f0_dielectric, base, f0_metal_weight), where
// f0_dielectric = 0.16 reflectance^2 and the weight is metallic (or the given f0, weight 0).
struct Material {
    vec3 ambient;
    vec3 base_color;
    float metallic;
    vec3 f0_dielectric;
    float f0_metal_weight;
    float alpha;         // roughness^2, roughness floored at 0.045
};
uniform Material u_material;

vec3 material_albedo() {
    return u_material.base_color;
}
