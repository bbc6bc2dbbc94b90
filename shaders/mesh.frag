// Fragment stage of every built-in mesh program (composed like mesh.vert).

layout(location = 0) out vec4 frag_color;

#include <lighting_fragment>
#include <shading_fragment>
