//! Log-log plot of the six curves with their fitted lines and read-off points, drawn through
//! slam-plot (plotters with an embedded font).

use std::path::Path;

use plotters::prelude::*;
use slam_plot::{FONT, Figure, Root, message};

use crate::analysis::ImuAnalysis;
use crate::error::{Error, Result};
use crate::identify::{FLICKER_FLOOR, NoiseParameters};
use crate::record::Sensor;

const SIZE: (u32, u32) = (1600, 700);
const AXIS_COLOURS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];

/// Draws `analysis` to `path`: SVG when the extension is `.svg`, PNG otherwise. Two panels,
/// gyroscope and accelerometer; per axis the curve (solid), the fitted −1/2, flat and +1/2
/// lines (dashed), and the read-off points: N at τ = 1 s (circle), K at τ = 3 s (triangle),
/// B at the curve minimum's τ (cross).
pub fn write_plot(analysis: &ImuAnalysis, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    slam_plot::write_figure(&AllanFigure(analysis), path, SIZE).map_err(|message| Error::Plot {
        path: path.to_path_buf(),
        message,
    })
}

struct AllanFigure<'a>(&'a ImuAnalysis);

impl Figure for AllanFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &Root<DB>) -> std::result::Result<(), String> {
        let analysis = self.0;
        let panels = root.split_evenly((1, 2));
        for (panel, (sensor, title, unit)) in panels.iter().zip([
            (Sensor::Gyroscope, "Gyroscope", "rad/s"),
            (Sensor::Accelerometer, "Accelerometer", "m/s²"),
        ]) {
            let axes: Vec<_> = analysis
                .axes
                .iter()
                .filter(|a| a.axis.sensor() == sensor)
                .collect();
            let points = || {
                axes.iter()
                    .flat_map(|a| a.adev.points.iter())
                    .filter(|p| p.adev > 0.0)
            };
            let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0_f64, f64::INFINITY, 0.0_f64);
            for p in points() {
                (x0, x1, y0, y1) = (x0.min(p.tau), x1.max(p.tau), y0.min(p.adev), y1.max(p.adev));
            }
            if !(x0 < x1 && y0 < y1) {
                continue; // nothing to draw on a log scale
            }
            let (y0, y1) = (y0 / 3.0, y1 * 2.0);
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("{title} Allan deviation"), (FONT, 26))
                .margin(16)
                .x_label_area_size(44)
                .y_label_area_size(80)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(message)?;
            chart
                .configure_mesh()
                .x_desc("τ [s]   (dashed: fitted lines; circle: N at 1 s, triangle: K at 3 s, cross: 0.664·B at the minimum)")
                .y_desc(format!("σ(τ) [{unit}]"))
                .label_style((FONT, 16))
                .x_labels(8)
                .y_labels(8)
                .y_label_formatter(&|y| format!("{y:.0e}"))
                .x_label_formatter(&|x| format!("{x}"))
                .draw()
                .map_err(message)?;
            let taus: Vec<f64> = (0..=100)
                .map(|i| x0 * (x1 / x0).powf(i as f64 / 100.0))
                .collect();
            let inside = |&(x, y): &(f64, f64)| (x0..=x1).contains(&x) && (y0..=y1).contains(&y);
            for (a, colour) in axes.iter().zip(AXIS_COLOURS) {
                let curve: Vec<(f64, f64)> = a
                    .adev
                    .points
                    .iter()
                    .filter(|p| p.adev > 0.0)
                    .map(|p| (p.tau, p.adev))
                    .collect();
                chart
                    .draw_series(LineSeries::new(curve, colour.stroke_width(2)))
                    .map_err(message)?
                    .label(a.axis.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                let NoiseParameters {
                    white_noise: n,
                    bias_instability: b,
                    random_walk: k,
                    minimum_tau,
                    ..
                } = a.noise;
                let lines: [Box<dyn Fn(f64) -> f64>; 3] = [
                    Box::new(|t: f64| n / t.sqrt()),
                    Box::new(|_| FLICKER_FLOOR * b),
                    Box::new(|t: f64| k * (t / 3.0).sqrt()),
                ];
                for line in &lines {
                    let pts: Vec<(f64, f64)> =
                        taus.iter().map(|&t| (t, line(t))).filter(inside).collect();
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, colour.mix(0.6).into()))
                        .map_err(message)?;
                }
                let style = colour.filled();
                let marks = [(1.0, n), (3.0, k), (minimum_tau, FLICKER_FLOOR * b)];
                chart
                    .draw_series(
                        [marks[0]]
                            .into_iter()
                            .filter(inside)
                            .map(|c| Circle::new(c, 6, style)),
                    )
                    .map_err(message)?;
                chart
                    .draw_series(
                        [marks[1]]
                            .into_iter()
                            .filter(inside)
                            .map(|c| TriangleMarker::new(c, 7, style)),
                    )
                    .map_err(message)?;
                chart
                    .draw_series(
                        [marks[2]]
                            .into_iter()
                            .filter(inside)
                            .map(|c| Cross::new(c, 7, colour.stroke_width(2))),
                    )
                    .map_err(message)?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerLeft)
                .label_font((FONT, 16))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(message)?;
        }
        Ok(())
    }
}
