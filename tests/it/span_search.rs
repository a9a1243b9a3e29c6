//! The span search of every span pass (`find_span` in shaders/include/spans.glsl), run by its
//! harness kernel on lines made to be hard for it.

use crate::gpu_common::with_gpu;

use beamseg::geometry::{pixel_centre_f32, side, CutLine};
use beamseg::gpu::run_shader;
use beamseg::segment::tables::GpuPiece;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A line through the centre of pixel (i, row), or one rounding step beside it, with a slope
/// from steep to nearly flat along the row.
fn line_near_a_centre(rng: &mut ChaCha8Rng, w: u32, h: u32) -> CutLine {
    let (x, y) = pixel_centre_f32(rng.random_range(0..w), rng.random_range(0..h), w, h);
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let a = sign * 10f32.powf(rng.random_range(-12.0..3.0));
    let b = rng.random_range(-3.0f32..3.0);
    let mut c = -(a * x + b * y);
    for _ in 0..rng.random_range(0..3) {
        c = if rng.random_bool(0.5) { c.next_up() } else { c.next_down() };
    }
    CutLine { a, b, c }
}

/// 3,000 pieces of one to three constraints, each a line through or beside a pixel centre (slopes
/// from 1e-12 to 1e3 along the row), on 24 rows each of a 997 x 61 image, with lines of huge and
/// tiny coefficients among them. Claim: each span the kernel finds is, pixel for pixel, the set of
/// centres on the wanted side of every constraint (the side function evaluated at each pixel of the
/// row), so the search's guess never changes its answer; and the cases are not all empty or whole.
#[test]
fn span_search_finds_each_pixel_the_side_function_keeps() {
    const W: u32 = 997;
    const H: u32 = 61;
    let mut rng = ChaCha8Rng::seed_from_u64(35);
    let mut lines: Vec<CutLine> = (0..4000).map(|_| line_near_a_centre(&mut rng, W, H)).collect();
    lines.extend([
        CutLine { a: 3e38, b: 3e38, c: 3e38 },
        CutLine { a: -1e-38, b: 1.0, c: 0.0 },
        CutLine { a: 1e-45, b: -2.0, c: 1.0 },
        CutLine { a: 1.0, b: 0.0, c: -0.999 },
        CutLine { a: -1.0, b: 1e-7, c: 1.0 },
    ]);
    let mut constraints = Vec::new();
    let mut pieces = Vec::new();
    for _ in 0..3000 {
        let first = constraints.len() as u32;
        for _ in 0..rng.random_range(1..=3) {
            constraints.push(rng.random_range(0..lines.len() as u32) << 1 | u32::from(rng.random_bool(0.5)));
        }
        let count = constraints.len() as u32 - first;
        pieces.push(GpuPiece {
            leaf: 0,
            first_constraint: first,
            constraint_count: count,
            _pad: 0,
            bbox: [-1.0, -1.0, 1.0, 1.0],
        });
    }
    let jobs: Vec<[u32; 2]> =
        (0..pieces.len() as u32).flat_map(|p| (0..24).map(move |k| [p, (p + 5 * k) % H])).collect();
    with_gpu(|gpu| {
        let bufs = (
            gpu.upload("lines", &lines).unwrap(),
            gpu.upload("pieces", &pieces).unwrap(),
            gpu.upload("constraints", &constraints).unwrap(),
            gpu.upload("jobs", &jobs).unwrap(),
            gpu.buffer("spans", 8 * jobs.len() as u64).unwrap(),
        );
        let push: [u32; 5] =
            [W, H, (1.0f32 / W as f32).to_bits(), (1.0f32 / H as f32).to_bits(), jobs.len() as u32];
        run_shader(
            gpu,
            "test_spans",
            &[
                ("Lines", &bufs.0),
                ("Pieces", &bufs.1),
                ("Constraints", &bufs.2),
                ("Jobs", &bufs.3),
                ("Spans", &bufs.4),
            ],
            bytemuck::cast_slice(&push),
            [jobs.len() as u32, 1, 1],
        )
        .unwrap();
        let spans: Vec<[i32; 2]> = bufs.4.read_first(jobs.len());
        let (mut partial, mut wrong) = (0, Vec::new());
        for (&[p, row], &[lo, hi]) in jobs.iter().zip(&spans) {
            let piece = &pieces[p as usize];
            let first = piece.first_constraint as usize;
            let keeps = |i: u32| {
                let (x, y) = pixel_centre_f32(i, row, W, H);
                constraints[first..first + piece.constraint_count as usize]
                    .iter()
                    .all(|&c| side(&lines[(c >> 1) as usize], x, y) == (c & 1 != 0))
            };
            let kept: Vec<u32> = (0..W).filter(|&i| keeps(i)).collect();
            let found: Vec<u32> = (lo.max(0) as u32..hi.max(0) as u32).collect();
            partial += usize::from(!kept.is_empty() && kept.len() < W as usize);
            if kept != found {
                wrong.push((p, row, [lo, hi], kept.first().copied(), kept.last().copied(), kept.len()));
            }
        }
        assert!(
            wrong.is_empty(),
            "{} of {} spans differ from the side function's pixels (piece, row, found, first kept, last \
             kept, count): {:?}",
            wrong.len(),
            jobs.len(),
            &wrong[..wrong.len().min(6)]
        );
        assert!(
            partial * 8 > jobs.len(),
            "only {partial} of {} spans are neither empty nor the whole row",
            jobs.len()
        );
    });
}
