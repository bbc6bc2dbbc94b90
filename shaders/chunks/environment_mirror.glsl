    {
        // The lecture's reflect(normalize(view), N), view pointing from the eye to P.
        vec3 R = reflect(-view_direction(v_position), N);
        vec3 env = texture(u_environment, u_lighting_to_world * R).rgb;
        color = clamp(mix(color, u_reflect_tint * env, u_reflect_strength), 0.0, 1.0);
    }
