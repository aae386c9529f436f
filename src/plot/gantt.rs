//! Gantt charts of a scheduler run: one lane per worker, one bar per work unit, from the
//! per-unit trace of `RunStats` (`docs/stats-format.md`). They show what the summary
//! numbers only assert — who idled, when, and how the units were cut (the slides' per-
//! thread timelines of static versus dynamic scheduling).

use super::{Figure, PALETTE, plot_err};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One work unit on one worker's lane, times in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bar {
    pub lane: u32,
    pub start_ms: f64,
    pub end_ms: f64,
}

/// Lanes of bars with a title; the x axis is time since the run started.
#[derive(Clone, Debug)]
pub struct Gantt {
    pub title: String,
    pub lanes: u32,
    pub bars: Vec<Bar>,
    /// Where the run ended (ms): drawn as the axis end, so idle tails are visible.
    pub wall_ms: f64,
}

impl Gantt {
    /// A chart of `rects` (lane, start ns, end ns) of a run that lasted `wall_ns`.
    pub fn from_units(
        title: &str,
        lanes: u32,
        wall_ns: u64,
        units: impl IntoIterator<Item = (u32, u64, u64)>,
    ) -> Gantt {
        let bars = units
            .into_iter()
            .map(|(lane, s, e)| Bar {
                lane,
                start_ms: s as f64 * 1e-6,
                end_ms: e as f64 * 1e-6,
            })
            .collect();
        Gantt {
            title: title.into(),
            lanes: lanes.max(1),
            bars,
            wall_ms: wall_ns as f64 * 1e-6,
        }
    }

    /// Writes `<stem>.svg` and `<stem>.png`.
    pub fn write(&self, stem: &std::path::Path) -> crate::Result<()> {
        super::write_figure(self, stem)
    }
}

impl Figure for Gantt {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> crate::Result<()> {
        root.fill(&WHITE).map_err(plot_err)?;
        let end = self
            .bars
            .iter()
            .map(|b| b.end_ms)
            .fold(self.wall_ms, f64::max)
            .max(1e-3);
        let lanes = self.lanes;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..end * 1.02, 0.0..lanes as f64)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("time since the run started (ms)")
            .y_desc("worker")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .y_labels(lanes as usize + 1)
            .y_label_formatter(&|v| {
                let k = v.floor();
                if (v - k - 0.5).abs() < 0.26 && k >= 0.0 && k < lanes as f64 {
                    format!("{}", k as u32)
                } else {
                    String::new()
                }
            })
            .x_label_formatter(&|v| super::format_tick(*v))
            .disable_y_mesh()
            .draw()
            .map_err(plot_err)?;
        // Alternate two shades per lane so unit boundaries stay visible when units abut.
        let mut count = vec![0usize; lanes as usize];
        let mut rects = Vec::with_capacity(self.bars.len());
        for b in &self.bars {
            let lane = b.lane.min(lanes - 1);
            let k = &mut count[lane as usize];
            let c = PALETTE[lane as usize % PALETTE.len()].mix(if (*k).is_multiple_of(2) {
                0.9
            } else {
                0.5
            });
            *k += 1;
            let y = lane as f64;
            rects.push(Rectangle::new(
                [(b.start_ms, y + 0.1), (b.end_ms, y + 0.9)],
                c.filled(),
            ));
        }
        chart.draw_series(rects).map_err(plot_err)?;
        // The run's end: everything right of a lane's last bar up to here is idle tail.
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(self.wall_ms, 0.0), (self.wall_ms, lanes as f64)],
                BLACK.stroke_width(1),
            )))
            .map_err(plot_err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chart is built from trace records in the stats units (ns → ms) and writes both
    /// formats.
    #[test]
    fn gantt_from_units_writes_svg_and_png() {
        let g = Gantt::from_units(
            "t",
            2,
            3_000_000,
            [(0, 0, 1_000_000), (1, 500_000, 2_500_000)],
        );
        assert_eq!(g.bars[1].start_ms, 0.5);
        assert_eq!(g.wall_ms, 3.0);
        let dir = std::env::temp_dir().join(format!("ptlab-gantt-{}", std::process::id()));
        g.write(&dir.join("g")).unwrap();
        assert_eq!(&std::fs::read(dir.join("g.png")).unwrap()[1..4], b"PNG");
        assert!(
            std::fs::read_to_string(dir.join("g.svg"))
                .unwrap()
                .contains("<rect")
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}
