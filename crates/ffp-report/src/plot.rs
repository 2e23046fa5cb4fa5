//! Log-log charts as SVG (plotters' SVG backend: text is left to the viewer's fonts).

use std::path::Path;

use plotters::prelude::*;

use crate::{ReportError, Result};

/// How a series marks its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circles.
    Circle,
    /// Filled triangles.
    Triangle,
    /// Crosses.
    Cross,
}

/// One labelled series of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points; non-positive or non-finite ones are not drawn.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub color: usize,
    /// Point marker.
    pub marker: Marker,
    /// Join the points with a line (in the given order).
    pub line: bool,
    /// Text next to each point (empty: none).
    pub labels: Vec<String>,
}

/// A chart on log-log axes, optionally with a highlighted Pareto front.
#[derive(Debug, Clone)]
pub struct LogLogChart {
    /// Caption.
    pub title: String,
    /// x-axis description.
    pub x_desc: String,
    /// y-axis description.
    pub y_desc: String,
    /// The series.
    pub series: Vec<Series>,
    /// Points of a Pareto front to join with a thick dashed-looking line, sorted by x.
    pub front: Vec<(f64, f64)>,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn usable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// The decade-padded range of positive values, a little wider than the data.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.1, 10.0);
    }
    if hi <= lo * 1.0001 {
        return (lo / 2.0, hi * 2.0);
    }
    (lo / 1.6, hi * 1.6)
}

fn plot_err<E: std::error::Error + Send + Sync>(
    path: &Path,
) -> impl Fn(DrawingAreaErrorKind<E>) -> ReportError + '_ {
    move |e| ReportError::Plot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

impl LogLogChart {
    /// Draws the chart to an SVG file of `size` pixels, written atomically
    /// ([`ffp_io::OutputFile`]): a previous plot stays whole until the new one is complete.
    ///
    /// # Errors
    /// [`ReportError::Plot`] when the chart cannot be drawn, [`ReportError::Output`] when the file
    /// cannot be written.
    pub fn draw_svg(&self, path: &Path, size: (u32, u32)) -> Result<()> {
        // In memory first: plotters' file backend creates the file in place, and writes what it
        // has drawn even when a drawing step fails.
        let mut svg = String::new();
        self.draw(&mut svg, path, size)?;
        ffp_io::write_file(path, svg.as_bytes())?;
        Ok(())
    }

    fn draw(&self, svg: &mut String, path: &Path, size: (u32, u32)) -> Result<()> {
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter())
                .chain(self.front.iter())
                .filter(|p| usable(p))
        };
        let (x0, x1) = log_range(pts().map(|p| p.0));
        let (y0, y1) = log_range(pts().map(|p| p.1));
        let root = SVGBackend::with_string(svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(path))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(plot_err(path))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_desc)
            .y_desc(&self.y_desc)
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .draw()
            .map_err(plot_err(path))?;
        if self.front.iter().filter(|p| usable(p)).count() >= 1 {
            let front: Vec<(f64, f64)> = self.front.iter().copied().filter(usable).collect();
            chart
                .draw_series(LineSeries::new(
                    front.clone(),
                    ShapeStyle::from(&BLACK.mix(0.35)).stroke_width(6),
                ))
                .map_err(plot_err(path))?
                .label("Pareto front")
                .legend(|(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 18, y)],
                        ShapeStyle::from(&BLACK.mix(0.35)).stroke_width(6),
                    )
                });
        }
        for s in &self.series {
            let color = PALETTE[s.color % PALETTE.len()];
            let points: Vec<(f64, f64)> = s.points.iter().copied().filter(usable).collect();
            if s.line && points.len() > 1 {
                chart
                    .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
                    .map_err(plot_err(path))?;
            }
            if !s.labels.is_empty() {
                let texts: Vec<((f64, f64), &String)> = s
                    .points
                    .iter()
                    .zip(&s.labels)
                    .filter(|(p, _)| usable(p))
                    .map(|(p, l)| (*p, l))
                    .collect();
                chart
                    .draw_series(texts.into_iter().map(|(c, l)| {
                        EmptyElement::at(c)
                            + Text::new(l.clone(), (6, -12), ("sans-serif", 10).into_font())
                    }))
                    .map_err(plot_err(path))?;
            }
            let marker = s.marker;
            let anno = match marker {
                Marker::Circle => {
                    chart.draw_series(points.iter().map(|&c| Circle::new(c, 4, color.filled())))
                }
                Marker::Triangle => chart.draw_series(
                    points
                        .iter()
                        .map(|&c| TriangleMarker::new(c, 6, color.filled())),
                ),
                Marker::Cross => chart.draw_series(
                    points
                        .iter()
                        .map(|&c| Cross::new(c, 5, color.stroke_width(2))),
                ),
            }
            .map_err(plot_err(path))?
            .label(&s.label);
            // The legend's element must outlive the backend's borrow: concrete shapes, not dyn.
            match marker {
                Marker::Circle => {
                    anno.legend(move |(x, y)| Circle::new((x + 9, y), 4, color.filled()))
                }
                Marker::Triangle => {
                    anno.legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, color.filled()))
                }
                Marker::Cross => {
                    anno.legend(move |(x, y)| Cross::new((x + 9, y), 5, color.stroke_width(2)))
                }
            };
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err(path))?;
        root.present().map_err(plot_err(path))?;
        Ok(())
    }
}

/// Axis labels: `1e-3`, `0.5`, `20`, `1e4`.
#[must_use]
pub fn short(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".to_owned()
    } else if !(1e-2..1e4).contains(&a) {
        let e = a.log10().floor();
        let m = v / 10f64.powf(e);
        if (m - m.round()).abs() < 1e-6 && m.round().abs() == 1.0 {
            format!("1e{e:.0}")
        } else {
            format!("{m:.1}e{e:.0}")
        }
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels() {
        assert_eq!(short(1e-3), "1e-3");
        assert_eq!(short(2.5e-5), "2.5e-5");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(20.0), "20");
        assert_eq!(short(1e5), "1e5");
    }

    #[test]
    fn draws_a_chart() {
        let dir = std::env::temp_dir().join(format!("ffp-report-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.svg");
        let chart = LogLogChart {
            title: "t".into(),
            x_desc: "x".into(),
            y_desc: "y".into(),
            series: vec![Series {
                label: "a".into(),
                points: vec![(1.0, 1e-1), (10.0, 1e-3), (0.0, 1.0)],
                color: 0,
                marker: Marker::Triangle,
                line: true,
                labels: vec!["p".into(), "q".into(), "r".into()],
            }],
            front: vec![(1.0, 1e-1), (10.0, 1e-3)],
        };
        std::fs::write(&path, b"the previous plot").unwrap();
        chart.draw_svg(&path, (400, 300)).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("Pareto front"));
        // Replaced through a temporary, none left behind.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // A folder that is not there is the output's error, and nothing is created.
        let missing = dir.join("absent").join("c.svg");
        let err = chart.draw_svg(&missing, (400, 300)).unwrap_err();
        assert!(matches!(err, ReportError::Output(_)), "{err}");
        assert!(err.to_string().contains("does not exist"), "{err}");
        assert!(!dir.join("absent").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
