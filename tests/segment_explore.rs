mod common;
use beamseg::segment::{segment, SegmentParams};

#[test]
fn explore() {
    for (name, scene) in common::all_scenes() {
        for level in 1..=4 {
            let t = segment(&scene, &SegmentParams::new(1.0, level));
            let s = &t.stats;
            println!("{name} L{level}: regions/level {:?} pieces/level {:?} leaves {} leaf_pieces {} lines {} refused {} ({:.2e}) ms {:.3} frags {} unconf {}",
                s.regions_per_level, s.pieces_per_level, s.leaves, s.leaf_pieces, s.lines, s.refused_splits, s.refused_split_area, s.total_ms, s.bsp_fragments, s.unconfirmed_interiors);
            if let Err(e) = common::check_coverage(&t, 128, 128, 2000, 1) { println!("  COVERAGE FAIL {e}"); }
            let traced = common::traced_paths(&scene, 1.0, 128, 128, level);
            let a = common::check_paths(&t, &traced, 128, 128);
            println!("  agree {:.5} disagree {} far {}", a.rate(), a.disagree, a.far_from_boundary.len());
            for f in a.far_from_boundary.iter().take(3) { println!("    {:?}", f); }
        }
    }
}
