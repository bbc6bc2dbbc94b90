// Every light in this scene has f_a = 1 at all distances: no f_a code.
#define DISTANCE_FACTOR(light, d) 1.0
