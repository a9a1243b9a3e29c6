//! The integration tests, one binary (`cargo test --release --test it`; a module per subject,
//! e.g. `cargo test --release --test it stability::`). One binary links once instead of once per
//! file. `memory_bounds` stays a binary of its own: it reads this process's peak memory, which
//! other tests running beside it would inflate.

mod common;
mod gpu_common;

mod accuracy_modes;
mod animation;
mod bench;
mod bvh_walks;
mod cli;
mod closed_form;
mod comment_items;
mod comment_refs;
mod effects;
mod examples;
mod glass;
mod gltf_scenes;
mod gpu_harness;
mod gpu_layout;
mod image_hashes;
mod obj_materials;
mod occluder_lists;
mod output_safety;
mod reference_tracer;
mod scene_files;
mod scene_json;
mod segment_clipping;
mod segment_counts;
mod segment_coverage;
mod segment_meshes;
mod segment_paths;
mod segment_robustness;
mod segmented_render;
mod shader_constants;
mod shadow_pieces;
mod shards;
mod source_layout;
mod span_search;
mod stability;
mod tiles;
mod trace_fallback;
mod traced_leaves;
