//! Plots of a [`BenchReport`] (PNG, `plotters`): time against resolution per mode (log–log), and
//! error against time per scene with the Pareto front drawn through the best trade-offs.

use beamseg::bench::{BenchRecord, BenchReport};
use beamseg::output::Outputs;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Where the font for axis labels is looked for (Debian package `fonts-dejavu-core`).
pub const FONT_PATHS: &[&str] =
    &["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"];

/// Registers the label font once; an error names the package to install.
fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let path = FONT_PATHS.iter().find(|p| Path::new(p).is_file()).ok_or_else(|| {
            format!("no font for plot labels at {FONT_PATHS:?}: install the Debian package fonts-dejavu-core")
        })?;
        let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
        plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
            .map_err(|_| format!("{path} is not a usable TrueType font"))
    })
    .clone()
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    C[i % C.len()]
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Width and height of a plot in pixels.
const SIZE: (u32, u32) = (900, 600);

/// Draws a plot with `draw` into an RGB buffer and stages it as the PNG `path` of `outputs`.
fn stage_plot(
    outputs: &mut Outputs,
    path: &Path,
    draw: impl FnOnce(&mut [u8]) -> Result<(), String>,
) -> Result<(), String> {
    let mut buf = vec![0u8; 3 * SIZE.0 as usize * SIZE.1 as usize];
    draw(&mut buf)?;
    outputs
        .stage(path, |tmp| {
            image::save_buffer_with_format(
                tmp,
                &buf,
                SIZE.0,
                SIZE.1,
                image::ColorType::Rgb8,
                image::ImageFormat::Png,
            )
        })
        .map_err(err)
}

/// Stages every plot of `report` into `dir` in `outputs`; returns the files staged.
pub fn write_plots(report: &BenchReport, dir: &Path, outputs: &mut Outputs) -> Result<Vec<PathBuf>, String> {
    ensure_font()?;
    let mut files = Vec::new();
    let mut groups: BTreeMap<(String, u32), Vec<&BenchRecord>> = BTreeMap::new();
    for r in &report.records {
        groups.entry((r.scene.clone(), r.level)).or_default().push(r);
    }
    for ((scene, level), recs) in &groups {
        let sizes: Vec<u64> = {
            let mut v: Vec<u64> = recs.iter().map(|r| u64::from(r.width) * u64::from(r.height)).collect();
            v.sort();
            v.dedup();
            v
        };
        if sizes.len() > 1 {
            let path = dir.join(format!("time-vs-size-{scene}-L{level}.png"));
            let title = format!("{scene}, level {level}: time vs resolution");
            stage_plot(outputs, &path, |buf| time_vs_size(buf, &title, recs, &report.device))?;
            files.push(path);
        }
        let largest = *sizes.last().unwrap_or(&0);
        let at: Vec<&BenchRecord> =
            recs.iter().copied().filter(|r| u64::from(r.width) * u64::from(r.height) == largest).collect();
        if at.iter().any(|r| r.error_vs_best.is_some()) {
            let (w, h) = (at[0].width, at[0].height);
            let path = dir.join(format!("error-vs-time-{scene}-L{level}-{w}x{h}.png"));
            let title = format!("{scene}, level {level}, {w}x{h}: error vs time");
            stage_plot(outputs, &path, |buf| error_vs_time(buf, &title, &at))?;
            files.push(path);
        }
    }
    Ok(files)
}

fn time_vs_size(buf: &mut [u8], title: &str, recs: &[&BenchRecord], device: &str) -> Result<(), String> {
    let root = BitMapBackend::with_buffer(buf, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let px = |r: &BenchRecord| f64::from(r.width) * f64::from(r.height);
    let (xmin, xmax) = recs.iter().fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(px(r)), b.max(px(r))));
    let (ymin, ymax) =
        recs.iter().fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(r.time_ms.median), b.max(r.time_ms.median)));
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title} ({device})"), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (xmin * 0.8..xmax * 1.25).log_scale(),
            (ymin.max(1e-3) * 0.7..ymax * 1.5).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("pixels")
        .y_desc("time per image, ms (GPU + segmentation)")
        .x_label_formatter(&|v| format!("{:.0}²", v.sqrt()))
        .draw()
        .map_err(err)?;
    let mut modes: Vec<&str> = recs.iter().map(|r| r.mode).collect();
    modes.dedup();
    modes.sort();
    modes.dedup();
    for (i, mode) in modes.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> =
            recs.iter().filter(|r| r.mode == *mode).map(|r| (px(r), r.time_ms.median.max(1e-3))).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let c = colour(i);
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(err)?
            .label(*mode)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled()))).map_err(err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

fn error_vs_time(buf: &mut [u8], title: &str, recs: &[&BenchRecord]) -> Result<(), String> {
    let root = BitMapBackend::with_buffer(buf, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let pts: Vec<(&str, f64, f64)> = recs
        .iter()
        .filter_map(|r| r.error_vs_best.map(|e| (r.mode, r.time_ms.median.max(1e-3), e.mean_abs)))
        .collect();
    let (xmin, xmax) = pts.iter().fold((f64::MAX, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let ymax = pts.iter().fold(0.0f64, |a, p| a.max(p.2)).max(0.01);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((xmin * 0.7..xmax * 1.4).log_scale(), 0.0..ymax * 1.15)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time per image, ms (log)")
        .y_desc("mean abs error vs the best image (reference-aa), 1/255")
        .draw()
        .map_err(err)?;
    // Pareto front: in order of time, every mode more accurate than all faster ones.
    let mut sorted = pts.clone();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for p in &sorted {
        if p.2 < best {
            best = p.2;
            front.push((p.1, p.2));
        }
    }
    chart
        .draw_series(LineSeries::new(front, BLACK.mix(0.5).stroke_width(1)))
        .map_err(err)?
        .label("Pareto front");
    for (i, (mode, t, e)) in pts.iter().enumerate() {
        let c = colour(i);
        chart.draw_series(std::iter::once(Circle::new((*t, *e), 6, c.filled()))).map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                mode.to_string(),
                (*t, *e + ymax * 0.03),
                ("sans-serif", 15),
            )))
            .map_err(err)?;
    }
    root.present().map_err(err)
}
