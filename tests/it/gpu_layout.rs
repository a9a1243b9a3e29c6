//! Every CPU struct sent to the GPU has exactly the size and member offsets that naga reflects
//! from the shaders that read it (std430 / std140), so nothing is kept in sync by comment.

use beamseg::geometry::CutLine;
use beamseg::gpu::{shader_spirv, ShaderInfo};
use beamseg::render::layout::{GpuBvhNode, GpuCounters, GpuFace, GpuFrame, GpuLight, GpuMaterial};
use beamseg::segment::tables::{GpuLeaf, GpuNode, GpuPiece};
use std::mem::{offset_of, size_of};

/// Checks one Rust struct against the GLSL struct `glsl` in `shader`: same size, and each listed
/// member (GLSL name, Rust offset) at the same offset, with every GLSL member listed.
fn check(shader: &str, glsl: &str, size: usize, members: &[(&str, usize)]) {
    let info = ShaderInfo::reflect(shader, shader_spirv(shader).unwrap()).unwrap();
    let layout = info.struct_layout(glsl).unwrap_or_else(|| panic!("{shader} has no struct {glsl}"));
    assert_eq!(layout.size as usize, size, "{glsl}: GLSL size {} vs Rust size {size}", layout.size);
    let glsl_names: Vec<&str> = layout.members.iter().map(|m| m.name.as_str()).collect();
    let rust_names: Vec<&str> = members.iter().map(|m| m.0).collect();
    assert_eq!(glsl_names, rust_names, "{glsl}: member lists differ");
    for (m, (name, offset)) in layout.members.iter().zip(members) {
        assert_eq!(
            m.offset as usize, *offset,
            "{glsl}.{name}: GLSL offset {} vs Rust offset {offset}",
            m.offset
        );
    }
}

/// Every pass that counts rays reads its counters as `GpuCounters` (counters.glsl), so no count
/// is read back by a magic index.
#[test]
fn ray_counters_match_every_counting_shader() {
    let counting: Vec<&str> = beamseg::gpu::SHADERS
        .iter()
        .map(|(name, ..)| *name)
        .filter(|name| {
            let info = ShaderInfo::reflect(name, shader_spirv(name).unwrap()).unwrap();
            info.bindings.iter().any(|b| b.name == "Counters")
        })
        .collect();
    assert!(counting.len() >= 7, "only {counting:?} bind ray counters");
    for shader in counting {
        check(
            shader,
            "RayCounters",
            size_of::<GpuCounters>(),
            &[
                ("reflection", offset_of!(GpuCounters, reflection)),
                ("shadow", offset_of!(GpuCounters, shadow)),
                ("supersampled", offset_of!(GpuCounters, supersampled)),
                ("traced_pixels", offset_of!(GpuCounters, traced_pixels)),
                ("refraction", offset_of!(GpuCounters, refraction)),
                ("glass_pixels", offset_of!(GpuCounters, glass_pixels)),
            ],
        );
    }
}

#[test]
fn scene_tables_match_the_tracer_shaders() {
    for shader in ["trace_reference", "shade_leaves", "test_nearest_hit"] {
        check(
            shader,
            "Frame",
            size_of::<GpuFrame>(),
            &[
                ("eye", offset_of!(GpuFrame, eye)),
                ("right", offset_of!(GpuFrame, right)),
                ("up", offset_of!(GpuFrame, up)),
                ("forward", offset_of!(GpuFrame, forward)),
                ("ambient", offset_of!(GpuFrame, ambient)),
                ("background", offset_of!(GpuFrame, background)),
                ("width", offset_of!(GpuFrame, width)),
                ("height", offset_of!(GpuFrame, height)),
                ("max_level", offset_of!(GpuFrame, max_level)),
                ("light_count", offset_of!(GpuFrame, light_count)),
                ("inv_width", offset_of!(GpuFrame, inv_width)),
                ("inv_height", offset_of!(GpuFrame, inv_height)),
                ("shadow_eps", offset_of!(GpuFrame, shadow_eps)),
                ("leave_tolerance", offset_of!(GpuFrame, leave_tolerance)),
                ("tile_x", offset_of!(GpuFrame, tile_x)),
                ("tile_y", offset_of!(GpuFrame, tile_y)),
                ("tile_w", offset_of!(GpuFrame, tile_w)),
                ("tile_h", offset_of!(GpuFrame, tile_h)),
            ],
        );
        check(
            shader,
            "Face",
            size_of::<GpuFace>(),
            &[
                ("plane", offset_of!(GpuFace, plane)),
                ("first_vertex", offset_of!(GpuFace, first_vertex)),
                ("vertex_count", offset_of!(GpuFace, vertex_count)),
                ("material", offset_of!(GpuFace, material)),
                ("flags", offset_of!(GpuFace, flags)),
            ],
        );
        // The nearest-hit kernel shades nothing: its module has no materials or lights.
        if shader != "test_nearest_hit" {
            check(
                shader,
                "Material",
                size_of::<GpuMaterial>(),
                &[
                    ("color_kd", offset_of!(GpuMaterial, color_kd)),
                    ("tint_ks", offset_of!(GpuMaterial, tint_ks)),
                ],
            );
            check(
                shader,
                "Light",
                size_of::<GpuLight>(),
                &[
                    ("position", offset_of!(GpuLight, position)),
                    ("shadows", offset_of!(GpuLight, shadows)),
                    ("intensity", offset_of!(GpuLight, intensity)),
                ],
            );
        }
        check(
            shader,
            "BvhNode",
            size_of::<GpuBvhNode>(),
            &[
                ("lo_a", offset_of!(GpuBvhNode, lo_a)),
                ("ref_a", offset_of!(GpuBvhNode, ref_a)),
                ("hi_a", offset_of!(GpuBvhNode, hi_a)),
                ("ref_b", offset_of!(GpuBvhNode, ref_b)),
                ("lo_b", offset_of!(GpuBvhNode, lo_b)),
                ("axis", offset_of!(GpuBvhNode, axis)),
                ("hi_b", offset_of!(GpuBvhNode, hi_b)),
            ],
        );
    }
}

#[test]
fn region_tables_match_the_raster_and_shading_shaders() {
    check(
        "raster_regions",
        "CutLine",
        size_of::<CutLine>(),
        &[("a", offset_of!(CutLine, a)), ("b", offset_of!(CutLine, b)), ("c", offset_of!(CutLine, c))],
    );
    check(
        "raster_regions",
        "Piece",
        size_of::<GpuPiece>(),
        &[
            ("leaf", offset_of!(GpuPiece, leaf)),
            ("first_constraint", offset_of!(GpuPiece, first_constraint)),
            ("constraint_count", offset_of!(GpuPiece, constraint_count)),
            ("pad", offset_of!(GpuPiece, _pad)),
            ("bbox", offset_of!(GpuPiece, bbox)),
        ],
    );
    check(
        "shade_leaves",
        "Leaf",
        size_of::<GpuLeaf>(),
        &[
            ("region", offset_of!(GpuLeaf, region)),
            ("path_offset", offset_of!(GpuLeaf, path_offset)),
            ("path_len", offset_of!(GpuLeaf, path_len)),
            ("face", offset_of!(GpuLeaf, face)),
            ("path_hash", offset_of!(GpuLeaf, path_hash)),
            ("pad", offset_of!(GpuLeaf, _pad)),
            ("interior", offset_of!(GpuLeaf, interior)),
        ],
    );
    check(
        "aa_boundary",
        "CutNode",
        size_of::<GpuNode>(),
        &[
            ("line", offset_of!(GpuNode, line)),
            ("child_false", offset_of!(GpuNode, child_false)),
            ("child_true", offset_of!(GpuNode, child_true)),
            ("pad", offset_of!(GpuNode, _pad)),
        ],
    );
}

#[test]
fn interp_samples_match_both_interp_shaders() {
    use beamseg::render::interp::GpuSample;
    for shader in ["shade_samples", "raster_interp"] {
        check(
            shader,
            "Sample",
            size_of::<GpuSample>(),
            &[
                ("ndc", offset_of!(GpuSample, ndc)),
                ("leaf", offset_of!(GpuSample, leaf)),
                ("pad", offset_of!(GpuSample, pad)),
            ],
        );
    }
}

/// That `shader` (reflected as `info`) has a block `block` whose array elements are `size` bytes.
fn assert_block_element(info: &ShaderInfo, shader: &str, block: &str, size: usize) {
    let b = info
        .bindings
        .iter()
        .find(|b| b.name == block)
        .unwrap_or_else(|| panic!("{shader} has no block {block}"));
    assert_eq!(
        b.min_size as usize, size,
        "{shader} {block} (binding {}): GLSL element {} bytes vs Rust {size}",
        b.binding, b.min_size
    );
}

/// The occluder tables (`occluders::OccluderLists`) are arrays of plain elements; the four
/// blocks that read them (pieces, pairs, test offsets, tests), wherever each shader puts them,
/// hold elements of exactly the Rust element's size, in every shader that reads them.
#[test]
fn occluder_tables_match_the_exact_shaders() {
    use beamseg::occluders::OccluderLists;
    fn element<T>(_: &[T]) -> usize {
        size_of::<T>()
    }
    let lists = OccluderLists::default();
    let want =
        [element(&lists.pieces), element(&lists.pairs), element(&lists.test_at), element(&lists.tests)];
    let blocks = ["OccluderPieces", "OccluderPairs", "OccluderTestAt", "OccluderTests"];
    for shader in ["shade_exact", "aa_boundary", "shade_spans_listed"] {
        let info = ShaderInfo::reflect(shader, shader_spirv(shader).unwrap()).unwrap();
        for (block, size) in blocks.into_iter().zip(want) {
            assert_block_element(&info, shader, block, size);
        }
    }
}

/// The closed-form tables (`closed_form::Forms`: leaf forms, forms) hold elements of exactly the
/// Rust element's size in both span shaders, and so do the lean pass's per-piece light masks.
#[test]
fn closed_form_tables_match_the_span_shaders() {
    use beamseg::closed_form::Forms;
    fn element<T>(_: &[T]) -> usize {
        size_of::<T>()
    }
    let forms = Forms::default();
    for shader in ["shade_spans", "shade_spans_listed"] {
        let info = ShaderInfo::reflect(shader, shader_spirv(shader).unwrap()).unwrap();
        for (block, size) in [("LeafForms", element(&forms.leaves)), ("Forms", element(&forms.forms))] {
            assert_block_element(&info, shader, block, size);
        }
        if shader == "shade_spans" {
            assert_block_element(&info, shader, "PieceMasks", size_of::<u32>());
        }
    }
}
