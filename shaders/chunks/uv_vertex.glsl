    v_uv = a_uv;
