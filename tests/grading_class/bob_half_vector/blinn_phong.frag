#version 410 core
// Bob: Blinn-Phong, one light at a time; H from the unnormalised sum of unit vectors.
in vec3 v_position;
in vec3 v_normal;

struct Material { vec3 ambient; vec3 diffuse; vec3 specular; float shininess; };
uniform Material u_material;
struct PointLight { vec3 position; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
uniform PointLight u_point[8];
uniform int u_num_point_lights;

layout(location = 0) out vec4 fragColour;

void main()
{
    vec3 normal = normalize(v_normal);
    vec3 toEye = normalize(vec3(0.0) - v_position);   // the eye is at the origin in eye space
    vec3 colour = vec3(0.0);
    for (int k = 0; k < u_num_point_lights; k++) {
        vec3 toLight = normalize(u_point[k].position - v_position);
        float dist = distance(u_point[k].position, v_position);
        vec3 halfway = normalize(toLight + toEye);
        float atten = 1.0 / (u_point[k].attenuation.x + u_point[k].attenuation.y * dist
                             + u_point[k].attenuation.z * dist * dist);
        atten = min(atten, 1.0);
        float lambert = dot(normal, toLight);
        vec3 ambient = u_material.ambient * u_point[k].ambient;
        vec3 diffuse = u_material.diffuse * u_point[k].diffuse * max(lambert, 0.0);
        vec3 specular = vec3(0.0);
        if (lambert > 0.0)
            specular = u_material.specular * u_point[k].specular
                       * pow(max(dot(normal, halfway), 0.0), u_material.shininess);
        colour += ambient + atten * (diffuse + specular);
    }
    fragColour = vec4(clamp(colour, vec3(0.0), vec3(1.0)), 1.0);
}
