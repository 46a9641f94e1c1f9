//! Pictures of an evaluation: the top view (x-y) of the aligned estimate over the reference
//! with the APE as colour, and the APE over time with its rmse, median and mean.
//!
//! Drawn through slam-plot (plotters with an embedded font).

use std::path::Path;

use plotters::prelude::*;
use slam_plot::{FONT, Figure, Root, message};

use crate::Evaluation;
use crate::error::{Error, Result};

const SIZE: (u32, u32) = (1600, 720);
const REFERENCE: RGBColor = RGBColor(110, 110, 110);

/// Draws `evaluation` to `path`: SVG when the extension is `.svg`, PNG otherwise. Left: the
/// top view, the aligned estimate coloured by its APE (blue low, red high; the caption gives
/// the range) under the reference as a thin grey line. Right: the APE over the reference time.
pub fn write_plot(evaluation: &Evaluation, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    slam_plot::write_figure(&EvaluationFigure(evaluation), path, SIZE).map_err(|message| {
        Error::Plot {
            path: path.to_path_buf(),
            message,
        }
    })
}

struct EvaluationFigure<'a>(&'a Evaluation);

/// A blue → cyan → yellow → red ramp for `t` in [0, 1].
fn ramp(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let stops = [
        (0.0, [49, 54, 149]),
        (0.35, [69, 170, 210]),
        (0.65, [250, 210, 60]),
        (1.0, [215, 40, 40]),
    ];
    let k = stops
        .windows(2)
        .position(|w| t <= w[1].0)
        .unwrap_or(stops.len() - 2);
    let ((t0, a), (t1, b)) = (stops[k], stops[k + 1]);
    let u = (t - t0) / (t1 - t0);
    let mix = |i: usize| (f64::from(a[i]) + u * (f64::from(b[i]) - f64::from(a[i]))).round() as u8;
    RGBColor(mix(0), mix(1), mix(2))
}

/// `[lo, hi]` padded by 5 %, never empty.
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

impl Figure for EvaluationFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Root<DB>) -> std::result::Result<(), String> {
        let ev = self.0;
        let (left, right) = root.split_horizontally(SIZE.0 / 2);
        let (e_min, e_max) = (ev.ape.min, ev.ape.max);
        let level = |e: f64| {
            if e_max > e_min {
                (e - e_min) / (e_max - e_min)
            } else {
                0.0
            }
        };

        // Top view with equal axis scales: one range for both, centred on the data.
        let xy = || {
            ev.reference
                .iter()
                .chain(&ev.aligned)
                .map(|p| p.translation)
        };
        let (x0, x1) = padded(xy().map(|p| p.x));
        let (y0, y1) = padded(xy().map(|p| p.y));
        let half = 0.5 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let mut top = ChartBuilder::on(&left)
            .caption(
                format!(
                    "Top view: APE {:.4}–{:.4} m (blue low to red high), reference grey",
                    e_min, e_max
                ),
                (FONT, 22),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
            .map_err(message)?;
        top.configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style((FONT, 16))
            .draw()
            .map_err(message)?;
        top.draw_series(ev.aligned.windows(2).zip(&ev.errors).map(|(w, &e)| {
            PathElement::new(
                vec![
                    (w[0].translation.x, w[0].translation.y),
                    (w[1].translation.x, w[1].translation.y),
                ],
                ramp(level(e)).stroke_width(3),
            )
        }))
        .map_err(message)?;
        top.draw_series(LineSeries::new(
            ev.reference
                .iter()
                .map(|p| (p.translation.x, p.translation.y)),
            REFERENCE.stroke_width(1),
        ))
        .map_err(message)?;

        // Error over time.
        let t0 = ev.stamps.first().copied().unwrap_or(0.0);
        let times: Vec<f64> = ev.stamps.iter().map(|t| t - t0).collect();
        let (ta, tb) = padded(times.iter().copied());
        let mut chart = ChartBuilder::on(&right)
            .caption(
                format!(
                    "APE over time: rmse {:.4}, median {:.4}, mean {:.4} m ({} poses)",
                    ev.ape.rmse, ev.ape.median, ev.ape.mean, ev.pairs
                ),
                (FONT, 22),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d(ta..tb, 0.0..e_max * 1.1 + 1e-9)
            .map_err(message)?;
        chart
            .configure_mesh()
            .x_desc("t [s] (dashed: rmse red, median green, mean blue)")
            .y_desc("APE [m]")
            .label_style((FONT, 16))
            .draw()
            .map_err(message)?;
        chart
            .draw_series(LineSeries::new(
                times.iter().copied().zip(ev.errors.iter().copied()),
                BLACK.stroke_width(1),
            ))
            .map_err(message)?;
        for (value, colour) in [
            (ev.ape.rmse, RED),
            (ev.ape.median, GREEN),
            (ev.ape.mean, BLUE),
        ] {
            chart
                .draw_series(DashedLineSeries::new(
                    [(ta, value), (tb, value)],
                    10,
                    6,
                    colour.stroke_width(2),
                ))
                .map_err(message)?;
        }
        Ok(())
    }
}
