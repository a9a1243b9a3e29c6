// Path hashes, twin of src/path.rs: word-wise FNV-1a over the face ids of a ray's path.
#ifndef PATH_GLSL
#define PATH_GLSL

const uint BACKGROUND = 0xffffffffu;
const uint TRACED = 0xfffffffeu;  // path::TRACED: the rest of a traced leaf's path is traced
const uint PATH_HASH_START = 2166136261u;

uint path_hash_push(uint h, uint face) {
    return (h ^ face) * 16777619u;
}

#endif
