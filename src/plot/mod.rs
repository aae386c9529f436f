//! Line charts for the experiment binaries (plotters), written as SVG and PNG.
//!
//! One concept: a [`Chart`] is axes (linear or log10 per axis), labelled series and a
//! legend. Every experiment draws through it so figures look alike and fonts are handled
//! once. The font (DejaVu Sans, `data/fonts/`, Bitstream Vera licence beside it) is
//! compiled into the binary and registered with plotters' `ab_glyph` backend, so no
//! system font and no fontconfig is needed to measure or rasterise text.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

mod gantt;
pub use gantt::{Bar, Gantt};

/// Legend placement (plotters' own enum, re-exported so callers need no plotters import).
pub use plotters::chart::SeriesLabelPosition as LegendPosition;

static FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");

/// Registers the embedded font as `sans-serif` (once per process).
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font compiled in; failure would be a build bug.
        if register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            panic!("embedded DejaVuSans.ttf is not a valid font");
        }
    });
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    /// Solid line with point markers (measured data).
    Solid,
    /// Thin dashed grey line without markers (reference slopes, guides).
    Guide,
}

/// One named polyline.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub stroke: Stroke,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            stroke: Stroke::Solid,
        }
    }
    pub fn guide(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            stroke: Stroke::Guide,
        }
    }
}

/// A line chart: title, axis labels and scales, series.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Where the legend box goes (upper right unless the data lives there).
    pub legend: LegendPosition,
}

/// Colour-blind-safe palette (Okabe–Ito) so samplers stay distinguishable, then three
/// darker extra colours for charts with more series (the scheduler scaling plots).
pub(crate) const PALETTE: [RGBColor; 11] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
    RGBColor(128, 128, 128),
    RGBColor(136, 34, 85),
    RGBColor(68, 68, 150),
];

/// Pixel size of every figure.
pub const SIZE: (u32, u32) = (900, 600);

/// Reference line `y = c·x^slope` through `(x0, y0)` over `[x0, x1]`: the dashed guides of
/// convergence plots, anchored at a measured point so they are comparable by eye.
pub fn slope_guide(slope: f64, (x0, y0): (f64, f64), x1: f64) -> Series {
    let pts = vec![(x0, y0), (x1, y0 * (x1 / x0).powf(slope))];
    Series::guide(format!("slope {slope}"), pts)
}

impl Chart {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            legend: LegendPosition::UpperRight,
        }
    }

    pub fn log_log(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }

    /// Writes `<stem>.svg` and `<stem>.png` (each through a temporary file and rename).
    pub fn write(&self, stem: &Path) -> crate::Result<()> {
        write_figure(self, stem)
    }

    /// Data range of all finite (and, on log axes, positive) points, padded a little.
    fn range(&self, x: bool) -> crate::Result<(f64, f64)> {
        let log = if x { self.log_x } else { self.log_y };
        let vals = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .map(|p| if x { p.0 } else { p.1 })
            .filter(|v| v.is_finite() && (!log || *v > 0.0));
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if !lo.is_finite() {
            return Err(crate::Error::Invalid(format!(
                "chart `{}` has no plottable points",
                self.title
            )));
        }
        Ok(if log {
            let (lo, hi) = if lo == hi {
                (lo / 2.0, hi * 2.0)
            } else {
                (lo, hi)
            };
            (lo / 1.2, hi * 1.2)
        } else {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
            (lo - pad, hi + pad)
        })
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let (x0, x1) = self.range(true)?;
        let (y0, y1) = self.range(false)?;
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90);
        // Four coordinate combinations are four types; one macro body draws them all.
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(&self.x_label)
                    .y_desc(&self.y_label)
                    .label_style(("sans-serif", 15))
                    .axis_desc_style(("sans-serif", 18))
                    .y_label_formatter(&|v| format_tick(*v))
                    .x_label_formatter(&|v| format_tick(*v))
                    .draw()
                    .map_err(plot_err)?;
                let mut colour = 0usize;
                let mut guide = 0usize;
                for s in &self.series {
                    let pts: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .copied()
                        .filter(|p| {
                            p.0.is_finite()
                                && p.1.is_finite()
                                && (!self.log_x || p.0 > 0.0)
                                && (!self.log_y || p.1 > 0.0)
                        })
                        .collect();
                    match s.stroke {
                        Stroke::Solid => {
                            let c = PALETTE[colour % PALETTE.len()];
                            colour += 1;
                            chart
                                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                                .map_err(plot_err)?
                                .label(&s.name)
                                .legend(move |(x, y)| {
                                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                                });
                            chart
                                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                                .map_err(plot_err)?;
                        }
                        Stroke::Guide => {
                            // Dash length tells guides apart (in the legend too).
                            let (dash, gap) = [(2, 3), (6, 4), (14, 4)][guide % 3];
                            guide += 1;
                            let g = RGBColor(110, 110, 110);
                            chart
                                .draw_series(DashedLineSeries::new(
                                    pts,
                                    dash,
                                    gap,
                                    g.stroke_width(1),
                                ))
                                .map_err(plot_err)?
                                .label(&s.name)
                                .legend(move |(x, y)| {
                                    DashedPathElement::new(
                                        vec![(x, y), (x + 20, y)],
                                        dash,
                                        gap,
                                        g.stroke_width(1),
                                    )
                                });
                        }
                    }
                }
                chart
                    .configure_series_labels()
                    .position(self.legend.clone())
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 14))
                    .draw()
                    .map_err(plot_err)?;
            }};
        }
        match (self.log_x, self.log_y) {
            (true, true) => body!(
                builder
                    .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                    .map_err(plot_err)?
            ),
            (false, true) => body!(
                builder
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(plot_err)?
            ),
            (true, false) => body!(
                builder
                    .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(plot_err)?
            ),
            (false, false) => body!(
                builder
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(plot_err)?
            ),
        }
        Ok(())
    }
}

impl Figure for Chart {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        self.draw_on(root)
    }
}

/// Something drawable on any plotters backend, so every figure kind (line [`Chart`],
/// [`Gantt`]) is written as SVG and PNG by the one [`write_figure`].
pub trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()>;
}

/// Writes `<stem>.svg` and `<stem>.png` of `fig` (each through a temporary file and
/// rename), with the embedded font registered.
pub fn write_figure<F: Figure>(fig: &F, stem: &Path) -> crate::Result<()> {
    register_fonts();
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    }
    let svg = stem.with_extension("svg");
    crate::film::write_atomic(&svg, |tmp| {
        let root = SVGBackend::new(tmp, SIZE).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(plot_err)
    })?;
    let png = stem.with_extension("png");
    crate::film::write_atomic(&png, |tmp| {
        // The bitmap encoder picks the format from the extension; the temporary name
        // ends in `.tmp`, so render to a buffer and encode it ourselves.
        let (w, h) = SIZE;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
            fig.draw(&root)?;
            root.present().map_err(plot_err)?;
        }
        let file = std::fs::File::create(tmp).map_err(|e| crate::Error::io(tmp, e))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| crate::Error::Invalid(format!("{}: {e}", tmp.display())))?;
        wr.write_image_data(&buf)
            .map_err(|e| crate::Error::Invalid(format!("{}: {e}", tmp.display())))
    })
}

/// Compact tick labels: plain for moderate magnitudes, scientific otherwise.
pub fn format_tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

pub(crate) fn plot_err<E: std::fmt::Debug>(e: E) -> crate::Error {
    crate::Error::Invalid(format!("plotting failed: {e:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels() {
        assert_eq!(format_tick(1.0), "1");
        assert_eq!(format_tick(256.0), "256");
        assert_eq!(format_tick(0.25), "0.25");
        assert_eq!(format_tick(1e-5), "1e-5");
    }

    #[test]
    fn writes_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("ptlab-plot-{}", std::process::id()));
        let mut c = Chart::new("t", "spp", "MSE").log_log();
        c.series
            .push(Series::new("a", vec![(1.0, 1.0), (2.0, 0.5), (4.0, 0.25)]));
        c.series.push(slope_guide(-2.0, (1.0, 1.0), 4.0));
        c.write(&dir.join("fig")).unwrap();
        let png = std::fs::read(dir.join("fig.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("fig.svg")).unwrap();
        assert!(svg.contains("<svg"));
        let _ = std::fs::remove_dir_all(dir);
    }
}
