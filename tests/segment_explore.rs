mod common;
use beamseg::segment::{segment, testing, SegmentParams};

#[test]
fn explore() {
    for n in [100usize, 1000, 10000, 40000] {
        let scene = testing::grid_scene(n);
        for level in [1u32, 3] {
            let t0 = std::time::Instant::now();
            let t = segment(&scene, &SegmentParams::new(1.0, level));
            let el = t0.elapsed().as_secs_f64()*1e3;
            println!("grid {n} faces {} L{level}: regions {:?} leaves {} pieces {} frags {} ms {:.2} (levels {:?})", scene.faces.len(), t.stats.regions_per_level, t.leaves.len(), t.pieces.len(), t.stats.bsp_fragments, el, t.stats.ms_per_level);
        }
    }
}
