    // conventions.attenuate_ambient: k_a I_a is dimmed by f_a too (LearnOpenGL's point light).
    for (int i = 0; i < NUM_POINT_LIGHTS; ++i) {
        vec3 to_light = u_point[i].position - P;
        float d = length(to_light);
        // A light exactly at the surface point has no direction: take N (full N.L).
        vec3 L = normalize_or(to_light, N);
        I += DISTANCE_FACTOR(u_point[i], d)
             * (u_material.ambient * u_point[i].ambient
                + reflect_direct(N, L, V, albedo, u_point[i].diffuse, u_point[i].specular));
    }
