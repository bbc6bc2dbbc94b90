#version 410 core
/*
 * Carol's Blinn-Phong.
 * Macros for the material and the lights, so the formula reads as in the lecture notes:
 *   I = ka Ia + fatt (kd Id max(N.L, 0) + ks Is max(N.H, 0)^n [N.L > 0])
 */
#define MAX_LIGHTS 8
#define KA u_material.ambient
#define KD u_material.diffuse
#define KS u_material.specular
#define SHININESS u_material.shininess
#define LIGHT u_point[i]
#define SATURATE(x) clamp((x), 0.0, 1.0)

in vec3 v_position;   // eye space
in vec3 v_normal;     // eye space, interpolated: not unit length

struct Material { vec3 ambient; vec3 diffuse; vec3 specular; float shininess; };
uniform Material u_material;
struct PointLight { vec3 position; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
uniform PointLight u_point[MAX_LIGHTS];
uniform int u_num_point_lights;

layout(location = 0) out vec4 color;

void main(void)
{
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-v_position);
    vec3 I = vec3(0.0);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_num_point_lights) break;
        vec3 Lv = LIGHT.position - v_position;
        float d = length(Lv);
        vec3 L = normalize(Lv);
        vec3 H = normalize(L + V);
        float fatt = min(1.0 / dot(LIGHT.attenuation, vec3(1.0, d, d * d)), 1.0);
        float NdotL = dot(N, L);
        vec3 diffuse = KD * LIGHT.diffuse * max(NdotL, 0.0);
        vec3 specular = NdotL > 0.0 ? KS * LIGHT.specular * pow(max(dot(N, H), 0.0), SHININESS) : vec3(0.0);
        I += KA * LIGHT.ambient + fatt * (diffuse + specular);
    }
    color = vec4(SATURATE(I), 1.0);
}
