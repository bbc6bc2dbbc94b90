    albedo *= texture(u_diffuse_map, v_uv).rgb;
