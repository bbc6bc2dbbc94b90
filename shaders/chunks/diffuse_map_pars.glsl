// A diffuse texture: its texels (linear RGB, no gamma) multiply k_d.
uniform sampler2D u_diffuse_map;
