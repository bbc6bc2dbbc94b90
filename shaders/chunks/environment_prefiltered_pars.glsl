// Glossy reflection, fast: one trilinear lookup in the cubemap's mip chain.  The CPU picks
// the level whose texels are as wide as the lobe (docs/tradeoff.md); box-filtered mips only
// approximate the lobe, and that approximation is the error this path trades for speed.
uniform float u_env_lod;

vec3 environment_glossy(vec3 R) {
    return textureLod(u_environment, R, u_env_lod).rgb;
}
