#version 410 core
// The lecture's Blinn-Phong fragment shader, written against shadeplay's interface
// (docs/shader-interface.md).  With the playground's starting scene it renders what the
// built-in "blinn_phong" renders (for point and spot lights without attenuation).

in vec3 v_position;   // the surface point, in lighting space (eye space by default)
in vec3 v_normal;     // its interpolated normal, same space, not unit length

struct Material {
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
    float shininess;
};
uniform Material u_material;

struct PointLight {
    vec3 position;
    vec3 attenuation;
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
};
uniform PointLight u_point[8];
uniform int u_num_point_lights;

struct SpotLight {
    vec3 position;
    vec3 direction;     // the cone axis D, unit length
    float cos_cutoff;   // cos(cutoff)
    float exponent;
    vec3 attenuation;
    vec3 ambient;
    vec3 diffuse;
    vec3 specular;
};
uniform SpotLight u_spot[8];
uniform int u_num_spot_lights;

layout(location = 0) out vec4 color;

void main(void)
{
    // Normalize the incoming N and V vectors (why? interpolation shortens them)
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-v_position);   // eye space: the eye is at the origin

    vec3 result = vec3(0.0);
    for (int i = 0; i < u_num_point_lights; ++i) {
        vec3 L = normalize(u_point[i].position - v_position);
        vec3 H = normalize(L + V);

        // Compute the diffuse and specular components for each fragment
        vec3 diffuse = max(dot(N, L), 0.0) * u_material.diffuse * u_point[i].diffuse;
        vec3 specular = pow(max(dot(N, H), 0.0), u_material.shininess)
                      * u_material.specular * u_point[i].specular;
        if (dot(N, L) <= 0.0) specular = vec3(0.0);  // no highlight on the dark side

        result += u_material.ambient * u_point[i].ambient + diffuse + specular;
    }
    for (int i = 0; i < u_num_spot_lights; ++i) {
        vec3 L = normalize(u_spot[i].position - v_position);
        vec3 H = normalize(L + V);

        // The lecture's spotlight: lit inside the cone, by max(-L.D, 0)^exponent
        float cos_angle = dot(-L, u_spot[i].direction);
        float spot = cos_angle >= u_spot[i].cos_cutoff ? pow(max(cos_angle, 0.0), u_spot[i].exponent) : 0.0;

        vec3 diffuse = max(dot(N, L), 0.0) * u_material.diffuse * u_spot[i].diffuse;
        vec3 specular = pow(max(dot(N, H), 0.0), u_material.shininess)
                      * u_material.specular * u_spot[i].specular;
        if (dot(N, L) <= 0.0) specular = vec3(0.0);

        result += u_material.ambient * u_spot[i].ambient + spot * (diffuse + specular);
    }
    color = vec4(clamp(result, 0.0, 1.0), 1.0);
}
