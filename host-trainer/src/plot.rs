//! Training curves: one metric against environment steps, one line per run.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Result, TrainError};

/// One labelled curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// `(environment steps, value)` points; NaN values are skipped.
    pub points: Vec<(f64, f64)>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Draws `curves` into `out`, an SVG file (the workspace builds plotters without a font
/// rasteriser, so only SVG can carry the axis labels).
///
/// # Errors
/// [`TrainError::Plot`] naming the file, also when it does not end in `.svg`.
pub fn plot_curves(curves: &[Curve], y_label: &str, out: &Path) -> Result<()> {
    let err = |e: String| TrainError::Plot { path: out.into(), message: e };
    if out.extension().is_none_or(|e| e != "svg") {
        return Err(err("expected an .svg file name".into()));
    }
    draw(SVGBackend::new(out, (900, 560)).into_drawing_area(), curves, y_label).map_err(err)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    curves: &[Curve],
    y_label: &str,
) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let finite = || curves.iter().flat_map(|c| c.points.iter().filter(|p| p.1.is_finite()));
    let x_max = finite().map(|p| p.0).fold(1.0, f64::max);
    let (lo, hi) =
        finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    let (lo, hi) = if lo.is_finite() { (lo, hi.max(lo + 1e-6)) } else { (0.0, 1.0) };
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))
        .map_err(e)?;
    chart.configure_mesh().x_desc("environment steps").y_desc(y_label).draw().map_err(e)?;
    for (k, c) in curves.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let pts: Vec<(f64, f64)> = c.points.iter().copied().filter(|p| p.1.is_finite()).collect();
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
            .map_err(e)?
            .label(c.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
