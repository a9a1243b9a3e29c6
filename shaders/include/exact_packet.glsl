// shade_along_path for packets of rays that share a known path (pixels of one piece): each face
// of the path is loaded once for the packet, and the shadow rays walk the BVH as packets
// (packet.glsl). The includer declares `paths` as for exact.glsl.
#ifndef EXACT_PACKET_GLSL
#define EXACT_PACKET_GLSL

#include "exact.glsl"
#include "packet.glsl"

// shade_along_path for the rays of mask `live`, ray r from o along unit d[r]: res[r] is what it
// gives for ray r.
void shade_along_path_packet(vec3 o, vec3 d[PACKET], uint live, uint offset, uint len, out PathResult res[PACKET]) {
    vec3 weight[PACKET];
    vec3 from[PACKET];
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        res[r] = empty_result();
        weight[r] = vec3(1.0);
        from[r] = o;
    }
    for (uint k = 0u; k < len; ++k) {
        uint f = paths[offset + k];
        if (f == TRACED) {
            break;
        }
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            res[r].hash = path_hash_push(res[r].hash, f);
        }
        if (f == BACKGROUND) {
            [[unroll]] for (int r = 0; r < PACKET; ++r) {
                res[r].color += weight[r] * frame.background.rgb;
            }
            break;
        }
        Face face = load_face(f);
        Material m = load_material(face.material);
        Face fs[PACKET];
        Material ms[PACKET];
        uint ids[PACKET];
        vec3 p[PACKET];
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            fs[r] = face;
            ms[r] = m;
            ids[r] = f;
            p[r] = path_point(face, from[r], d[r]);
        }
        vec3 c[PACKET];
        shade_packet(fs, ms, ids, p, k + 1u, live, res, c);
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            res[r].color += weight[r] * c[r];
            if (k + 1u < len) {
                reflect_step(face, m, p[r], from[r], d[r], weight[r]);
                res[r].reflection_rays += 1u;
            }
        }
    }
}

#endif
