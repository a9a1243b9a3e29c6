// The ray counters every tracing pass adds to (`GpuCounters` in src/render/layout.rs; a test
// checks the two against naga's reflection). Each shader binds one at its own binding:
//   layout(std430, set = 0, binding = N) buffer Counters { RayCounters counters; };
#ifndef COUNTERS_GLSL
#define COUNTERS_GLSL

struct RayCounters {
    uint reflection;    // reflected rays traced
    uint shadow;        // shadow rays traced
    uint supersampled;  // pixels supersampled (aa_boundary only)
    uint traced_pixels; // pixels of traced leaves traced (trace_leaves only)
    uint refraction;    // refracted rays traced (glass)
    uint glass_pixels;  // pixels (primary rays) whose ray tree met glass
};

#endif
