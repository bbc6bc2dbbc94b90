    {
        // A glossy reflection: the environment seen through the lobe around the mirror direction.
        vec3 R = reflect(-view_direction(v_position), N);
        vec3 env = environment_glossy(normalize_or(u_lighting_to_world * R, N));
        color = clamp(mix(color, u_reflect_tint * env, u_reflect_strength), 0.0, 1.0);
    }
