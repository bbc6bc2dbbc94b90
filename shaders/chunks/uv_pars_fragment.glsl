in vec2 v_uv;
