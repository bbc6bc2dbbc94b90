#version 410 core
// Erin: one function per term.
in vec3 v_position;
in vec3 v_normal;

struct Material { vec3 ambient; vec3 diffuse; vec3 specular; float shininess; };
uniform Material u_material;
struct PointLight { vec3 position; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
uniform PointLight u_point[8];
uniform int u_num_point_lights;

layout(location = 0) out vec4 color;

float attenuation(PointLight light, float d)
{
    return min(1.0 / (light.attenuation.x + light.attenuation.y * d + light.attenuation.z * d * d), 1.0);
}

vec3 blinn_phong(PointLight light, vec3 P, vec3 N, vec3 V)
{
    vec3 L = normalize(light.position - P);
    float n_dot_l = dot(N, L);
    vec3 diffuse = u_material.diffuse * light.diffuse * max(n_dot_l, 0.0);
    if (n_dot_l <= 0.0)
        return diffuse;  // facing away: no highlight
    vec3 H = normalize(L + V);
    return diffuse + u_material.specular * light.specular * pow(max(dot(N, H), 0.0), u_material.shininess);
}

void main(void)
{
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-v_position);
    vec3 total = vec3(0.0);
    for (int i = 0; i < u_num_point_lights; ++i) {
        float d = length(u_point[i].position - v_position);
        total += u_material.ambient * u_point[i].ambient + attenuation(u_point[i], d) * blinn_phong(u_point[i], v_position, N, V);
    }
    color = vec4(min(total, vec3(1.0)), 1.0);
}
