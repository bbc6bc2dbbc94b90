    {
        vec3 n = decode_normal(texture(u_normal_map, v_uv).rgb);
        n.xy *= u_normal_strength;
        // A texel that does not tilt leaves N exactly as it is (not N re-rounded).
        if (n.x != 0.0 || n.y != 0.0) {
            N = normalize_or(v_tangent * n.x + v_bitangent * n.y + N * n.z, N);
        }
    }
