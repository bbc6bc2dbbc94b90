    for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) {
        vec3 to_light = u_spot[i].position - P;
        float d = length(to_light);
        vec3 L = normalize_or(to_light, N);
        I += u_material.ambient * u_spot[i].ambient
           + spot_factor(u_spot[i], L) * DISTANCE_FACTOR(u_spot[i], d)
             * reflect_direct(N, L, V, albedo, u_spot[i].diffuse, u_spot[i].specular);
    }
