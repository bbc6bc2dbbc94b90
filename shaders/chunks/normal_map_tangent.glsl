    {
        vec3 n = decode_normal(texture(u_normal_map, v_uv).rgb);
        n.xy *= u_normal_strength;
        N = normalize_or(v_tangent * n.x + v_bitangent * n.y + N * n.z, N);
    }
