//! Training curves: one metric against environment steps, one line per run, or per group of
//! runs (seeds) their mean with the band from their minimum to their maximum.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{Result, TrainError};

/// One run's `(environment steps, value)` points.
pub type Run = Vec<(f64, f64)>;

/// One labelled curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// `(environment steps, value)` points; NaN values are skipped.
    pub points: Vec<(f64, f64)>,
    /// `(environment steps, low, high)` of a group of runs, drawn shaded under the line.
    pub band: Vec<(f64, f64, f64)>,
}

impl Curve {
    /// One run.
    pub fn single(label: String, points: Vec<(f64, f64)>) -> Curve {
        Curve { label, points, band: Vec::new() }
    }

    /// The mean of `runs` at every step count that all of them logged with a finite value, and
    /// their minimum and maximum there. With one run, that run.
    pub fn mean_of(label: &str, runs: &[Run]) -> Curve {
        let Some((first, rest)) = runs.split_first() else {
            return Curve::single(label.into(), Vec::new());
        };
        let at = |run: &Run, x: f64| run.iter().find(|p| p.0 == x && p.1.is_finite()).map(|p| p.1);
        let (mut points, mut band) = (Vec::new(), Vec::new());
        for &(x, y) in first.iter().filter(|p| p.1.is_finite()) {
            let Some(ys) = rest.iter().map(|r| at(r, x)).collect::<Option<Vec<f64>>>() else {
                continue;
            };
            let all = || std::iter::once(y).chain(ys.iter().copied());
            points.push((x, all().sum::<f64>() / runs.len() as f64));
            band.push((
                x,
                all().fold(f64::INFINITY, f64::min),
                all().fold(f64::NEG_INFINITY, f64::max),
            ));
        }
        let label = match runs.len() {
            1 => label.to_owned(),
            n => format!("{label} (mean of {n} seeds, band min-max)"),
        };
        Curve { label, points, band: if runs.len() > 1 { band } else { Vec::new() } }
    }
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
    let bands = || curves.iter().flat_map(|c| c.band.iter().flat_map(|b| [(b.0, b.1), (b.0, b.2)]));
    let finite = || {
        curves
            .iter()
            .flat_map(|c| c.points.iter().copied())
            .chain(bands())
            .filter(|p| p.1.is_finite())
    };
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
        if !c.band.is_empty() {
            let upper = c.band.iter().map(|&(x, _, hi)| (x, hi));
            let outline: Vec<(f64, f64)> =
                upper.chain(c.band.iter().rev().map(|&(x, lo, _)| (x, lo))).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(outline, colour.mix(0.2).filled())))
                .map_err(e)?;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_of_seeds_keeps_common_steps_and_bands_them() {
        let a = vec![(0.0, 1.0), (10.0, 2.0), (20.0, f64::NAN)];
        let b = vec![(0.0, 3.0), (10.0, 6.0), (20.0, 1.0)];
        let c = Curve::mean_of("td3", &[a.clone(), b]);
        assert_eq!(c.points, vec![(0.0, 2.0), (10.0, 4.0)]);
        assert_eq!(c.band, vec![(0.0, 1.0, 3.0), (10.0, 2.0, 6.0)]);
        assert!(c.label.contains("2 seeds"), "{}", c.label);
        let one = Curve::mean_of("td3", &[a]);
        assert_eq!((one.label.as_str(), one.band.len(), one.points.len()), ("td3", 0, 2));
    }
}
