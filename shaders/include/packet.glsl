// Packet tracing (the reference tracer, exact's passes): an invocation traces the rays of
// PACKET neighbouring pixels together, so that each BVH node and face is loaded once for all of
// them. On llvmpipe a storage-buffer load at a per-lane offset is a loop over the SIMD lanes for
// every component, and those loads dominate a one-ray walk (docs/lavapipe.md); here they are
// shared by the packet while the tests stay per ray. Every ray gets the very answer of its
// one-ray query (trace.glsl): it tests a node's faces only where it entered the node's box and
// all its ancestors', with its own arithmetic (the same helper functions), and the nearest hit
// and its ties do not depend on the order of the walk.
#ifndef PACKET_GLSL
#define PACKET_GLSL
#extension GL_EXT_control_flow_attributes : require

#include "trace.glsl"

// Rays per packet (2 x 2 pixels). Stack entries keep the packet's mask in their top bits.
const int PACKET = 4;
const int PACKET_SHIFT = 32 - PACKET;
const uint PACKET_NODE = (1u << PACKET_SHIFT) - 1u;

// The hits of the rays of mask m with one face: intersect_face per ray, each vertex loaded once.
// shear holds ray_shear(d) of every ray; t is -1 where a ray misses or is not in m.
void intersect_face_packet(vec3 o[PACKET], vec3 d[PACKET], Shear shear[PACKET], uint m, Face face,
                           bool one_sided, out float t[PACKET]) {
    float denom[PACKET];
    vec2 p[PACKET];
    bool has_pos[PACKET];
    bool has_neg[PACKET];
    vec3 last = vertices[face.first_vertex + face.vertex_count - 1u].xyz;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        precise float dn = dot(face.plane.xyz, d[r]);
        denom[r] = dn;
        p[r] = sheared(shear[r], last, o[r]);
        has_pos[r] = false;
        has_neg[r] = false;
    }
    for (uint i = 0u; i < face.vertex_count; ++i) {
        vec3 v = vertices[face.first_vertex + i].xyz;
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            vec2 q = sheared(shear[r], v, o[r]);
            float e = edge_function(p[r], q);
            has_pos[r] = has_pos[r] || e > 0.0;
            has_neg[r] = has_neg[r] || e < 0.0;
            p[r] = q;
        }
    }
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        float tr = plane_hit(face.plane, o[r], denom[r]);
        bool hit = (m & (1u << r)) != 0u && faces_ray(denom[r], one_sided) && !(has_pos[r] && has_neg[r]);
        t[r] = hit && tr > 0.0 ? tr : -1.0;
    }
}

// bvh_walk for the rays of mask `live`, ray r ignoring face exclude[r]. Without any_hit: best[r]
// is ray r's nearest front-facing hit below best_t[r] and past leave_t_min (NO_FACE: none), the nearer child first by
// ray 0's direction. With any_hit: best[r] is a face blocking the open segment (eps, 1 - eps).
// Returns the mask of the rays that found a face.
uint packet_walk(vec3 o[PACKET], vec3 d[PACKET], uint exclude[PACKET], uint live, bool any_hit,
                 float eps, inout float best_t[PACKET], out uint best[PACKET]) {
    vec3 inv_d[PACKET];
    Shear shear[PACKET];
    float lo[PACKET];
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        inv_d[r] = safe_inverse(d[r]);
        shear[r] = ray_shear(d[r]);
        best[r] = NO_FACE;
        lo[r] = any_hit ? eps : leave_t_min(o[r], d[r], exclude[r]);
    }
    uint found = 0u;
    uint stack[STACK_SIZE];
    int sp = 0;
    uint node = 0u;
    uint mask = live;
    while (true) {
        BvhNode n = nodes[node];
        uint entered = 0u;
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            if ((mask & (1u << r)) != 0u && box_hit(n, o[r], inv_d[r], best_t[r])) {
                entered |= 1u << r;
            }
        }
        if (entered != 0u) {
            if (n.count >= INNER_NODE) {
                bool right_first = !any_hit && d[0][n.count & 3u] < 0.0;
                uint left = node + 1u;
                if (sp < STACK_SIZE) {
                    stack[sp++] = (right_first ? left : n.right_or_first) | (entered << PACKET_SHIFT);
                }
                node = right_first ? n.right_or_first : left;
                mask = entered;
                continue;
            }
            for (uint k = 0u; k < n.count; ++k) {
                uint f = face_order[n.right_or_first + k];
                uint m = entered;
                [[unroll]] for (int r = 0; r < PACKET; ++r) {
                    if (f == exclude[r]) {
                        m &= ~(1u << r);
                    }
                }
                float t[PACKET];
                intersect_face_packet(o, d, shear, m, faces[f], !any_hit, t);
                [[unroll]] for (int r = 0; r < PACKET; ++r) {
                    if (any_hit) {
                        if (t[r] > lo[r] && t[r] < 1.0 - eps) {
                            found |= 1u << r;
                            best[r] = f;
                        }
                    } else if (t[r] > lo[r] && nearer(t[r], f, best_t[r], best[r])) {
                        best_t[r] = t[r];
                        best[r] = f;
                        found |= 1u << r;
                    }
                }
                if (any_hit) {
                    entered &= ~found;
                }
            }
            if (any_hit && (live & ~found) == 0u) {
                break;
            }
        }
        if (sp == 0) {
            break;
        }
        uint e = stack[--sp];
        node = e & PACKET_NODE;
        mask = e >> PACKET_SHIFT;
        if (any_hit) {
            mask &= ~found;
        }
    }
    return found;
}

// Which rays of mask `need` have their segment p[r] -> p[r] + l[r] blocked by a face other than
// from[r] (occluded per ray).
uint packet_occluded(vec3 p[PACKET], vec3 l[PACKET], uint from[PACKET], uint need) {
    float t_max[PACKET];
    uint blocker[PACKET];
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        t_max[r] = 1.0;
    }
    if (need == 0u) {
        return 0u;
    }
    return packet_walk(p, l, from, need, true, frame.shadow_eps, t_max, blocker);
}

// The rays of `remaining` that share the first one's keys (key_a[r], key_b[r]: e.g. a piece and
// an occluder cell), and those keys: a pass whose packet may span several pieces shades one
// group at a time, taking groups until none remains.
uint packet_group(uint remaining, uint key_a[PACKET], uint key_b[PACKET], out uint lead_a, out uint lead_b) {
    uint lead = uint(findLSB(remaining));
    lead_a = 0u;
    lead_b = 0u;
    // Constant indices only: a dynamic one would put the arrays in per-lane memory.
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        if (uint(r) == lead) {
            lead_a = key_a[r];
            lead_b = key_b[r];
        }
    }
    uint group = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        if ((remaining & (1u << r)) != 0u && key_a[r] == lead_a && key_b[r] == lead_b) {
            group |= 1u << r;
        }
    }
    return group;
}

// The shadow test of shade_packet: the BVH any-hit walk, the rays of `need` as one packet (all
// of them traced). An includer may define PACKET_OCCLUDED to a function with this signature that
// answers the same question from what it knows (exact: the occluder lists, occluders_packet.glsl),
// setting `traced` to the rays it tested.
uint packet_bvh_occluded(vec3 p[PACKET], vec3 l[PACKET], uint from[PACKET], uint need, uint level, uint light,
                         out uint traced) {
    traced = need;
    return packet_occluded(p, l, from, need);
}

#ifdef PACKET_OCCLUDED
uint PACKET_OCCLUDED(vec3 p[PACKET], vec3 l[PACKET], uint from[PACKET], uint need, uint level, uint light,
                     out uint traced);
#else
#define PACKET_OCCLUDED packet_bvh_occluded
#endif

// shade_local for the rays of mask `live`, ray r at point p[r] of face f[r] (record face[r],
// material m[r]), the level-th face of its path: the same helpers with the lights in the same
// order, the shadow rays of each light traced as one packet. Adds to res[r]'s shadow rays and
// mask; c[r] is what shade_local returns.
void shade_packet(Face face[PACKET], Material m[PACKET], uint f[PACKET], vec3 p[PACKET], uint level, uint live,
                  inout PathResult res[PACKET], out vec3 c[PACKET]) {
    uint lit = 0u;
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        c[r] = frame.ambient.rgb * m[r].color_kd.rgb;
        if ((live & (1u << r)) != 0u && EFFECT_LAMBERT && m[r].color_kd.a > 0.0) {
            lit |= 1u << r;
        }
    }
    // Spec constants are tested on their own: naga cannot read OpSpecConstantOp (e.g. a `!`).
    for (uint i = 0u; EFFECT_LAMBERT && i < LIGHT_COUNT; ++i) {
        Light light = lights[i];
        vec3 l[PACKET];
        float dist2[PACKET];
        float cosine[PACKET];
        uint need = 0u;
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            cosine[r] = light_cosine(face[r].plane.xyz, p[r], light, l[r], dist2[r]);
            if ((lit & (1u << r)) != 0u && cosine[r] > 0.0 && EFFECT_SHADOWS && light.shadows != 0u) {
                need |= 1u << r;
            }
        }
        uint traced = 0u;
        uint blocked = PACKET_OCCLUDED(p, l, f, need, level, i, traced);
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            uint bit = 1u << r;
            if ((lit & bit) != 0u && cosine[r] > 0.0) {
                if ((traced & bit) != 0u) {
                    res[r].shadow_rays += 1u;
                }
                if ((blocked & bit) != 0u) {
                    res[r].shadow_mask |= shadow_bit(i, level);
                } else {
                    c[r] += light_term(m[r].color_kd.rgb, m[r].color_kd.a, light, cosine[r], dist2[r]);
                }
            }
        }
    }
}

// trace_on for the rays of mask `live`: ray r from o[r] along unit d[r], arriving at first_level
// with weight[r] and exclude[r], down to max_level, adding to res[r] what trace_on adds.
void trace_packet_on(inout PathResult res[PACKET], vec3 o[PACKET], vec3 d[PACKET], vec3 weight[PACKET],
                     uint exclude[PACKET], uint live, uint first_level, uint max_level) {
    for (uint level = first_level; level <= max_level && live != 0u; ++level) {
        float t[PACKET];
        uint f[PACKET];
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            t[r] = 3.0e38;
        }
        uint hit = packet_walk(o, d, exclude, live, false, 0.0, t, f) & live;
        vec3 p[PACKET];
        Face face[PACKET];
        Material m[PACKET];
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            uint bit = 1u << r;
            if ((live & bit) != 0u && (hit & bit) == 0u) {
                res[r].color += weight[r] * frame.background.rgb;
                res[r].hash = path_hash_push(res[r].hash, BACKGROUND);
            }
            if ((hit & bit) != 0u) {
                res[r].hash = path_hash_push(res[r].hash, f[r]);
            }
            face[r] = faces[(hit & bit) != 0u ? f[r] : 0u];
            m[r] = materials[face[r].material];
            p[r] = o[r] + d[r] * t[r];
        }
        live = hit;
        vec3 c[PACKET];
        shade_packet(face, m, f, p, level, live, res, c);
        [[unroll]] for (int r = 0; r < PACKET; ++r) {
            uint bit = 1u << r;
            if ((live & bit) != 0u) {
                res[r].color += weight[r] * c[r];
                if (!reflects_on(face[r], level, max_level)) {
                    live &= ~bit;
                } else {
                    reflect_step(face[r], m[r], p[r], o[r], d[r], weight[r]);
                    exclude[r] = f[r];
                    res[r].reflection_rays += 1u;
                }
            }
        }
    }
}

// trace_path for the rays of mask `live` from o[r] along unit d[r]: res[r] is what trace_path
// gives for ray r.
void trace_packet(vec3 o[PACKET], vec3 d[PACKET], uint live, uint max_level, out PathResult res[PACKET]) {
    vec3 weight[PACKET];
    uint exclude[PACKET];
    [[unroll]] for (int r = 0; r < PACKET; ++r) {
        res[r] = empty_result();
        weight[r] = vec3(1.0);
        exclude[r] = NO_FACE;
    }
    trace_packet_on(res, o, d, weight, exclude, live, 1u, max_level);
}

#endif
