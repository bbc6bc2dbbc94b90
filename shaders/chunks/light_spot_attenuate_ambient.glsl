    // conventions.attenuate_ambient: k_a I_a is dimmed by f_spot f_a too (LearnOpenGL's spot
    // light in its multiple-lights chapter: ambient *= attenuation * intensity).
    for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) {
        vec3 to_light = u_spot[i].position - P;
        float d = length(to_light);
        vec3 L = normalize_or(to_light, N);
        I += spot_factor(u_spot[i], L) * DISTANCE_FACTOR(u_spot[i], d)
             * (u_material.ambient * u_spot[i].ambient
                + reflect_direct(N, L, V, albedo, u_spot[i].diffuse, u_spot[i].specular));
    }
