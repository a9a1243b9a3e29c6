//! `bench`'s reports of its records: the Markdown tables (every mode; the peer comparison; the
//! ground truths' rays per second) and the CSV.

use super::{BenchRecord, BenchReport};
use std::fmt::Write as _;

/// A configuration whose repeats lost more than this share of the CPU to other guests is named
/// in the report's host line.
const NOTED_STEAL: f64 = 0.05;

impl BenchReport {
    /// The host line of the Markdown reports: how much CPU time other guests of the hypervisor
    /// took during the run, and which configurations lost over 5% (their times are inflated and
    /// noisier than a quiet host's). Empty where the system does not say.
    pub fn host_note(&self) -> String {
        let Some(share) = self.host_steal_share else { return String::new() };
        let mut s = format!(
            "Host: {:.1}% of the machine's CPU time went to other guests of its hypervisor (steal) during the run",
            100.0 * share
        );
        let noted: Vec<String> = self
            .records
            .iter()
            .filter_map(|r| {
                let x = r.host_steal_share.filter(|&x| x > NOTED_STEAL)?;
                Some(format!(
                    "{} L{} {}x{} {} ({:.0}%)",
                    r.scene,
                    r.level,
                    r.width,
                    r.height,
                    r.mode,
                    100.0 * x
                ))
            })
            .collect();
        if noted.is_empty() {
            s.push_str(".\n\n");
        } else {
            let over = 100.0 * NOTED_STEAL;
            let _ = write!(s, "; over {over:.0}% while timing {}", noted.join(", "));
            s.push_str(": those times are inflated and noisier than a quiet host's.\n\n");
        }
        s
    }

    /// The peer comparison as a Markdown table: per scene, level and size, the peer's time and
    /// error against the reference, and each beamseg mode's time and speed-up over the peer.
    /// Empty without a peer row.
    pub fn to_peer_markdown(&self) -> String {
        let peers: Vec<&BenchRecord> = self.records.iter().filter(|r| r.peer).collect();
        let Some(first) = peers.first() else { return String::new() };
        let modes: Vec<&'static str> = {
            let mut m: Vec<&'static str> = Vec::new();
            for r in &self.records {
                if r.speedup_vs_peer.is_some() && !r.peer && r.mode != "regions" && !m.contains(&r.mode) {
                    m.push(r.mode);
                }
            }
            m
        };
        let mut s = format!("beamseg vs {} ({}); times in ms (median), speed-up over the peer in brackets; the peer's error is against beamseg's reference.\n\n", first.mode, self.peer_notes.join("; "));
        s.push_str(&self.host_note());
        let _ = write!(s, "| scene | level | size | {} ms | >1/255 vs reference |", first.mode);
        for m in &modes {
            let _ = write!(s, " {m} |");
        }
        s.push('\n');
        s.push_str(&"|---".repeat(5 + modes.len()));
        s.push_str("|\n");
        for p in &peers {
            let off = p.error.map_or("–".to_owned(), |e| format!("{:.2}%", 100.0 * e.frac_off));
            let _ = write!(
                s,
                "| {} | {}/{} | {}x{} | {:.1} | {} |",
                p.scene, p.level_used, p.level, p.width, p.height, p.time_ms.median, off
            );
            for m in &modes {
                let cell = self
                    .records
                    .iter()
                    .find(|r| {
                        !r.peer
                            && r.mode == *m
                            && r.scene == p.scene
                            && r.level == p.level
                            && (r.width, r.height) == (p.width, p.height)
                    })
                    .map_or("–".to_owned(), |r| {
                        let traced = if r.traced { ", traced" } else { "" };
                        format!("{:.1} ({:.2}x{traced})", r.time_ms.median, r.speedup_vs_peer.unwrap_or(0.0))
                    });
                let _ = write!(s, " {cell} |");
            }
            s.push('\n');
        }
        s
    }

    /// The records as CSV (one line per configuration, header first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "scene,mode,width,height,level,level_used,effects,repeats,time_ms_median,time_ms_min,time_ms_max,gpu_ms_median,cpu_ms_median,speedup,ground_truth,psnr_db,mean_abs_err,max_abs_err,frac_off_1,rays_primary,rays_reflection,rays_shadow,rays_refraction,mrays_per_s,leaves,traced,traced_share,peer,speedup_vs_peer,passes\n",
        );
        for r in &self.records {
            let (psnr, mean, max, frac) = match r.error {
                Some(e) => (
                    e.psnr_db.map_or("inf".to_owned(), |p| format!("{p:.3}")),
                    format!("{:.5}", e.mean_abs),
                    e.max_abs.to_string(),
                    format!("{:.6}", e.frac_off),
                ),
                None => (String::new(), String::new(), String::new(), String::new()),
            };
            let passes: Vec<String> = r.passes.iter().map(|(k, v)| format!("{k}={v:.3}")).collect();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.2},{},{},{},{},{},{},{},{},{},{:.3},{},{},{:.6},{},{},{}",
                r.scene,
                r.mode,
                r.width,
                r.height,
                r.level,
                r.level_used,
                r.effects,
                r.repeats,
                r.time_ms.median,
                r.time_ms.min,
                r.time_ms.max,
                r.gpu_ms.median,
                r.cpu_ms.median,
                r.speedup,
                r.ground_truth,
                psnr,
                mean,
                max,
                frac,
                r.rays[0],
                r.rays[1],
                r.rays[2],
                r.rays[3],
                r.mrays_per_s[4],
                r.leaves,
                r.traced,
                r.traced_share,
                r.peer,
                r.speedup_vs_peer.map_or(String::new(), |v| format!("{v:.3}")),
                passes.join(";")
            );
        }
        s
    }

    /// The records as a Markdown table.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Device: {} ({}); median of {} repeats after one warm-up; time = GPU passes + CPU work (segmentation, for exact modes the occluder lists, for traced renders the bins of projected faces); error vs the ground truth in 8-bit sRGB.\n\n",
            self.device, self.driver, self.repeat
        );
        s.push_str(&self.host_note());
        s.push_str("| scene | level | size | mode | time ms (min–max) | CPU ms | speed-up | vs | PSNR dB | mean err /255 | >1/255 | rays |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.records {
            let (psnr, mean, off) = match r.error {
                Some(e) => (
                    e.psnr_db.map_or("∞".to_owned(), |p| format!("{p:.1}")),
                    format!("{:.3}", e.mean_abs),
                    format!("{:.2}%", 100.0 * e.frac_off),
                ),
                None => ("–".into(), "–".into(), "–".into()),
            };
            let _ = writeln!(
                s,
                "| {} | {}/{} | {}x{} | {} | {:.1} ({:.1}–{:.1}) | {:.2} | {:.1}x | {} | {} | {} | {} | {} |",
                r.scene,
                r.level_used,
                r.level,
                r.width,
                r.height,
                if r.traced {
                    format!("{} (traced: fallback)", r.mode)
                } else if r.traced_share > 0.0 {
                    format!("{} ({:.2}% px traced)", r.mode, 100.0 * r.traced_share)
                } else {
                    r.mode.to_string()
                },
                r.time_ms.median,
                r.time_ms.min,
                r.time_ms.max,
                r.cpu_ms.median,
                r.speedup,
                r.ground_truth,
                psnr,
                mean,
                off,
                r.rays.iter().sum::<u64>()
            );
        }
        s.push_str(&self.to_rays_markdown());
        s
    }

    /// The ground truths' rays per second (the per-pixel tracer's throughput), as a Markdown
    /// table; empty without a ground truth among the records.
    pub fn to_rays_markdown(&self) -> String {
        let truths: Vec<&BenchRecord> =
            self.records.iter().filter(|r| matches!(r.mode, "reference" | "reference-aa")).collect();
        if truths.is_empty() {
            return String::new();
        }
        let mut s = String::from(
            "\nRays per second of the per-pixel tracer (millions of rays per second of its time):\n\n\
             | scene | level | size | mode | primary | reflection | shadow | refraction | all |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in truths {
            let [p, f, sh, rf, all] = r.mrays_per_s;
            let _ = writeln!(
                s,
                "| {} | {}/{} | {}x{} | {} | {p:.1} | {f:.1} | {sh:.1} | {rf:.1} | {all:.1} |",
                r.scene, r.level_used, r.level, r.width, r.height, r.mode
            );
        }
        s
    }
}
