#version 410

// The Cookbook's cartoon shading (third edition, chapter 4, "Creating a cartoon shading
// effect"): the diffuse term quantised as floor(s.n * levels) / levels, so the band
// nearest the terminator is black, with the ambient term under it.
in vec3 Position;
in vec3 Normal;

uniform struct LightInfo {
    vec4 Position; // eye coordinates
    vec3 La;       // ambient intensity
    vec3 L;        // diffuse and specular intensity
} Light;

uniform struct MaterialInfo {
    vec3 Ka;
    vec3 Kd;
} Material;

const int levels = 3;
const float scaleFactor = 1.0 / levels;

layout (location = 0) out vec4 FragColor;

vec3 toonShade() {
    vec3 n = normalize(Normal);
    vec3 s = normalize(Light.Position.xyz - Position);
    vec3 ambient = Light.La * Material.Ka;
    float sDotN = max(dot(s, n), 0.0);
    vec3 diffuse = Material.Kd * floor(sDotN * levels) * scaleFactor;
    return ambient + Light.L * diffuse;
}

void main() {
    FragColor = vec4(toonShade(), 1.0);
}
