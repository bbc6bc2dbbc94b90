    // The TBN frame, built here as in the lecture: T is a surface direction, so it moves
    // with the model matrix; N moves with its inverse transpose; Gram-Schmidt keeps T
    // perpendicular to N under non-uniform scale, and B = w (N x T).
    {
        vec3 N = normalize_or(v_normal, vec3(0.0, 0.0, 1.0));
        vec3 T = mat3(u_model) * a_tangent.xyz;
        T = normalize_or(T - N * dot(N, T), vec3(1.0, 0.0, 0.0));
        v_tangent = T;
        v_bitangent = a_tangent.w * cross(N, T);
    }
