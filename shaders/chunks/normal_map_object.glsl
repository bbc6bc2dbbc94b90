    {
        vec3 mapped = normalize_or(u_normal_matrix * decode_normal(texture(u_normal_map, v_uv).rgb), N);
        N = normalize_or(mix(N, mapped, u_normal_strength), N);
    }
