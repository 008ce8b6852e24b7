//! PNG and SVG figures of TP models and time responses (plotters).
//!
//! Text is laid out with a TrueType font found at `TPKIT_FONT` or in the usual system locations
//! (DejaVu Sans, Liberation Sans; Debian's `fonts-dejavu-core`); without one the figures cannot be
//! drawn and [`write_figure`] says so.

use crate::error::{Error, Result};
use crate::studies::design::{DesignSearchReport, FrontierPoint};
use crate::studies::region::{Observed, RegionMap};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tp_core::TpModel;

const FONT_CANDIDATES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers a font for the labels once; true when one is available.
fn font() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let env = std::env::var("TPKIT_FONT").ok();
        for path in env.iter().map(String::as_str).chain(FONT_CANDIDATES) {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

fn err<E: std::fmt::Display>(e: E) -> Error {
    Error::Output(e.to_string())
}

/// A named series y(x).
pub struct Series<'a> {
    /// Legend label.
    pub label: String,
    /// x values.
    pub x: &'a [f64],
    /// y values.
    pub y: Vec<f64>,
}

/// One panel: title, axis labels, series.
pub struct Panel<'a> {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series<'a>>,
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, panels: &[Panel<'_>], cols: usize) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    for (panel, area) in panels.iter().zip(areas) {
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.x.iter().copied()));
        let (y0, y1) = range(panel.series.iter().flat_map(|s| s.y.iter().copied()));
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart.configure_mesh().x_desc(&panel.x_label).y_desc(&panel.y_label).label_style(("sans-serif", 12)).draw().map_err(err)?;
        for (i, s) in panel.series.iter().enumerate() {
            let color = palette[i % palette.len()];
            chart
                .draw_series(LineSeries::new(s.x.iter().copied().zip(s.y.iter().copied()), color.stroke_width(2)))
                .map_err(err)?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Creates the figure's directory and checks that labels can be drawn.
fn prepare(stem: &Path) -> Result<()> {
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    if !font() {
        return Err(Error::Output(format!(
            "no TrueType font for the figure labels: set TPKIT_FONT to a .ttf file or install fonts-dejavu-core (looked in {FONT_CANDIDATES:?})"
        )));
    }
    Ok(())
}

/// Writes `stem.png` and `stem.svg`; returns the files written.
pub fn write_figure(stem: &Path, title: &str, panels: &[Panel<'_>], cols: usize, size: (u32, u32)) -> Result<Vec<PathBuf>> {
    prepare(stem)?;
    let svg = stem.with_extension("svg");
    draw(SVGBackend::new(&svg, size).into_drawing_area(), title, panels, cols)?;
    let png = stem.with_extension("png");
    draw(BitMapBackend::new(&png, size).into_drawing_area(), title, panels, cols)?;
    Ok(vec![png, svg])
}

/// The weighting functions of every mode of a TP model (paper Figures 1–3).
pub fn weighting_functions(tp: &TpModel, names: &[&str], title: &str, stem: &Path) -> Result<Vec<PathBuf>> {
    let panels: Vec<Panel<'_>> = (0..tp.grid().dim())
        .map(|n| {
            let w = tp.weights(n);
            let x = tp.grid().axis(n).points();
            Panel {
                title: format!("{} ({} weighting functions)", names.get(n).copied().unwrap_or("p"), w.ncols()),
                x_label: names.get(n).copied().unwrap_or("p").to_string(),
                y_label: "w".into(),
                series: (0..w.ncols())
                    .map(|j| Series { label: format!("w{}", j + 1), x, y: (0..w.nrows()).map(|i| w[(i, j)]).collect() })
                    .collect(),
            }
        })
        .collect();
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let rows = panels.len().div_ceil(cols) as u32;
    write_figure(stem, title, &panels, cols, (520 * cols as u32, 360 * rows + 40))
}

/// The colour and legend of each observed outcome of a stability map.
fn outcome_style(o: Observed) -> (RGBColor, &'static str) {
    match o {
        Observed::Converged => (RGBColor(44, 160, 44), "converged"),
        Observed::NotConverged => (RGBColor(255, 127, 14), "completed, not converged"),
        Observed::LeftDomain => (RGBColor(148, 103, 189), "left Ω"),
        Observed::Diverged => (RGBColor(214, 39, 40), "diverged"),
    }
}

fn draw_region<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, map: &RegionMap, labels: [&str; 2], title: &str) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let [xs, ys] = &map.values;
    let pad = |v: &[f64]| {
        let (lo, hi) = (v[0], v[v.len() - 1]);
        let d = 0.04 * (hi - lo);
        (lo - d)..(hi + d)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(pad(xs), pad(ys))
        .map_err(err)?;
    chart.configure_mesh().x_desc(labels[0]).y_desc(labels[1]).label_style(("sans-serif", 12)).draw().map_err(err)?;
    let ny = ys.len();
    for o in [Observed::Converged, Observed::NotConverged, Observed::LeftDomain, Observed::Diverged] {
        let (color, label) = outcome_style(o);
        let pts: Vec<(f64, f64)> = (0..map.observed.len()).filter(|&k| map.observed[k] == o).map(|k| (xs[k / ny], ys[k % ny])).collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
    }
    if !map.certified_boundary.is_empty() {
        chart
            .draw_series(LineSeries::new(map.certified_boundary.iter().copied(), BLACK.stroke_width(2)))
            .map_err(err)?
            .label("boundary of the certified region")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    }
    let certified: Vec<(f64, f64)> = (0..map.observed.len()).filter(|&k| map.certified(k)).map(|k| (xs[k / ny], ys[k % ny])).collect();
    if !certified.is_empty() {
        chart
            .draw_series(certified.iter().map(|&p| Circle::new(p, 7, BLACK.stroke_width(1))))
            .map_err(err)?
            .label("certified (inside the invariant ellipsoid)")
            .legend(|(x, y)| Circle::new((x + 8, y), 7, BLACK.stroke_width(1)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The certified-against-observed stability map of a slice of initial states: one dot per
/// initial state coloured by what the simulation showed, ringed when the certificate covers it.
pub fn stability_region(map: &RegionMap, labels: [&str; 2], title: &str, stem: &Path) -> Result<Vec<PathBuf>> {
    prepare(stem)?;
    let size = (760, 620);
    let svg = stem.with_extension("svg");
    draw_region(SVGBackend::new(&svg, size).into_drawing_area(), map, labels, title)?;
    let png = stem.with_extension("png");
    draw_region(BitMapBackend::new(&png, size).into_drawing_area(), map, labels, title)?;
    Ok(vec![png, svg])
}

/// One panel of the frontier figure: settling time (y) against max |u| (x, logarithmic).
fn draw_frontier_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rep: &DesignSearchReport,
    settling: fn(&FrontierPoint) -> f64,
    pareto: fn(&FrontierPoint) -> bool,
    (name, paper_settling): (&str, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let pts: Vec<&FrontierPoint> = rep.frontier.iter().filter(|p| settling(p).is_finite() && p.peak_control > 0.0).collect();
    let paper_peak = rep.settings.targets.peak_control;
    let (mut x0, mut x1) = pts.iter().fold((paper_peak, paper_peak), |(a, b), p| (a.min(p.peak_control), b.max(p.peak_control)));
    (x0, x1) = (x0 / 1.5, x1 * 1.5);
    let y1 = pts.iter().map(|p| settling(p)).fold(paper_settling, f64::max) * 1.08;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{name} settling vs max |u|"), ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((x0..x1).log_scale(), 0.0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("max |u| (log)")
        .y_desc(format!("{name} settling [s]"))
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(150, 150, 150);
    let red = RGBColor(214, 39, 40);
    chart
        .draw_series(pts.iter().filter(|p| !pareto(p)).map(|p| Circle::new((p.peak_control, settling(p)), 3, grey.filled())))
        .map_err(err)?
        .label("verified design, simulated")
        .legend(move |(x, y)| Circle::new((x + 8, y), 3, grey.filled()));
    chart
        .draw_series(pts.iter().filter(|p| pareto(p)).map(|p| Circle::new((p.peak_control, settling(p)), 5, red.filled())))
        .map_err(err)?
        .label("Pareto point")
        .legend(move |(x, y)| Circle::new((x + 8, y), 5, red.filled()));
    if let Some(b) = rep.best.map(|b| &rep.frontier[b]) {
        chart
            .draw_series([Cross::new((b.peak_control, settling(b)), 8, BLACK.stroke_width(2))])
            .map_err(err)?
            .label("closest to the paper's targets")
            .legend(|(x, y)| Cross::new((x + 8, y), 6, BLACK.stroke_width(2)));
    }
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series([
            PathElement::new(vec![(x0, paper_settling), (x1, paper_settling)], blue.stroke_width(1)),
            PathElement::new(vec![(paper_peak, 0.0), (paper_peak, y1)], blue.stroke_width(1)),
        ])
        .map_err(err)?
        .label(format!("paper's targets: {paper_settling} s, |u| ≤ {paper_peak}"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], blue.stroke_width(1)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    Ok(())
}

fn draw_frontier<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, rep: &DesignSearchReport, title: &str) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 18)).map_err(err)?;
    let areas = root.split_evenly((1, 2));
    let t = &rep.settings.targets;
    draw_frontier_panel(&areas[0], rep, |p| p.plunge_settling, |p| p.pareto_plunge, ("plunge", t.plunge_settling))?;
    draw_frontier_panel(&areas[1], rep, |p| p.pitch_settling, |p| p.pareto_pitch, ("pitch", t.pitch_settling))?;
    root.present().map_err(err)?;
    Ok(())
}

/// The design search's frontier: per frontier point (a verified design's true-state run from one
/// observer start) the plunge and the pitch settling time against max |u|, the Pareto points of
/// each plane marked, the point closest to the paper's targets crossed, the targets drawn.
pub fn design_frontier(rep: &DesignSearchReport, title: &str, stem: &Path) -> Result<Vec<PathBuf>> {
    prepare(stem)?;
    let size = (1200, 560);
    let svg = stem.with_extension("svg");
    draw_frontier(SVGBackend::new(&svg, size).into_drawing_area(), rep, title)?;
    let png = stem.with_extension("png");
    draw_frontier(BitMapBackend::new(&png, size).into_drawing_area(), rep, title)?;
    Ok(vec![png, svg])
}
