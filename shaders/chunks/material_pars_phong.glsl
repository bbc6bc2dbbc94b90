// k_a, k_d, k_s and the shininess n of the lecture's Phong model.
struct Material {
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
    float shininess;
};
uniform Material u_material;

vec3 material_albedo() {
    return u_material.diffuse;
}
