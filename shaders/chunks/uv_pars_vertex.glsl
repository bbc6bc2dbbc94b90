layout(location = 3) in vec2 a_uv;
out vec2 v_uv;
