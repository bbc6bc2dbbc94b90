#version 410 core
// Hana: a typo in a variable name.
in vec3 v_position;
in vec3 v_normal;

struct Material { vec3 ambient; vec3 diffuse; vec3 specular; float shininess; };
uniform Material u_material;
struct PointLight { vec3 position; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
uniform PointLight u_point[8];
uniform int u_num_point_lights;

layout(location = 0) out vec4 color;

void main(void)
{
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-v_position);
    vec3 result = vec3(0.0);
    for (int i = 0; i < u_num_point_lights; ++i) {
        vec3 to_light = u_point[i].position - v_position;
        float d = length(to_light);
        vec3 L = to_light / d;
        vec3 H = normalize(L + V);
        vec3 c = u_point[i].attenuation;
        float f_a = min(1.0 / (c.x + c.y * d + c.z * d * d), 1.0);
        float n_dot_l = dot(N, L);
        vec3 diffuse = max(n_dot_L, 0.0) * u_material.diffuse * u_point[i].diffuse;
        float lobe = pow(max(dot(N, H), 0.0), u_material.shininess);
        vec3 specular = n_dot_l > 0.0 ? lobe * u_material.specular * u_point[i].specular : vec3(0.0);
        result += u_material.ambient * u_point[i].ambient + f_a * (diffuse + specular);
    }
    color = vec4(clamp(result, 0.0, 1.0), 1.0);
}
