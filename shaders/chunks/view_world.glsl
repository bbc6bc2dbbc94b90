// Lighting in world space: V points from the surface to the camera's eye.
uniform vec3 u_eye;

vec3 view_direction(vec3 P) {
    return normalize_or(u_eye - P, vec3(0.0, 0.0, 1.0));
}
