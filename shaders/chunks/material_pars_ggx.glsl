// Filament's metallic-roughness material, reduced on the CPU (float64) to what the
// BRDF needs: the Lambert colour, the normal-incidence Fresnel reflectance and alpha.
struct Material {
    vec3 ambient;
    vec3 diffuse_color;  // (1 - metallic) * base colour (k_d)
    vec3 f0;             // 0.16 reflectance^2 (1 - metallic) + base colour * metallic, or given
    float alpha;         // roughness^2, roughness floored at 0.045
};
uniform Material u_material;
