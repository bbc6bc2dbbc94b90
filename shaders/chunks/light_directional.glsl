    for (int i = 0; i < NUM_DIRECTIONAL_LIGHTS; ++i) {
        I += u_material.ambient * u_directional[i].ambient
           + reflect_direct(N, u_directional[i].to_light, V, albedo,
                            u_directional[i].diffuse, u_directional[i].specular);
    }
