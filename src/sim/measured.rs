//! Reading real `ptlab render --stats` files — offline shared-memory runs, MPI
//! master–worker runs and MPI interactive runs (`docs/stats-format.md`) — into what the
//! simulator is validated against and what it builds its cost map from.

use crate::sched::UnitRecord;
use serde_json::Value;
use std::path::Path;

/// One measured run.
#[derive(Clone, Debug)]
pub struct Measured {
    pub scheduler: String,
    /// Workers of the trace: threads (shared memory) or ranks (MPI).
    pub workers: usize,
    pub threads: usize,
    pub ranks: usize,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub wall_ns: f64,
    /// Interactive MPI runs: median frame time (ns; the first frames pay warm-up and the
    /// machine's load spikes, the median is the steady frame).
    pub frame_ns: Option<f64>,
    /// Σ of every worker's rendering time (ns): from the units, or for interactive MPI runs
    /// from the ranks' `busy_seconds`.
    pub busy_total_ns: f64,
    pub units: Vec<UnitRecord>,
}

fn bad(path: &Path, what: &str) -> crate::Error {
    crate::Error::Invalid(format!(
        "{}: not a ptlab stats file ({what})",
        path.display()
    ))
}

impl Measured {
    pub fn load(path: &Path) -> crate::Result<Measured> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::Error::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| crate::Error::Invalid(format!("{}: {e}", path.display())))?;
        let prov = v
            .get("provenance")
            .ok_or_else(|| bad(path, "no `provenance`"))?;
        let num = |o: &Value, k: &str| -> crate::Result<f64> {
            o.get(k)
                .and_then(Value::as_f64)
                .ok_or_else(|| bad(path, &format!("no number `{k}`")))
        };
        let width = num(prov, "width")? as u32;
        let height = num(prov, "height")? as u32;
        let threads = num(prov, "threads")? as usize;
        let ranks = num(prov, "ranks").unwrap_or(1.0) as usize;
        let scheduler = prov
            .get("scheduler")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        if let Some(inter) = v.get("interactive") {
            let mut frames: Vec<f64> = inter
                .get("frame_seconds")
                .and_then(Value::as_array)
                .ok_or_else(|| bad(path, "no `interactive.frame_seconds`"))?
                .iter()
                .filter_map(Value::as_f64)
                .collect();
            if frames.is_empty() {
                return Err(bad(path, "no frames"));
            }
            frames.sort_by(f64::total_cmp);
            let median = frames[frames.len() / 2] * 1e9;
            let busy: f64 = inter
                .get("comm")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .filter_map(|c| c.get("busy_seconds").and_then(Value::as_f64))
                        .sum::<f64>()
                })
                .unwrap_or(0.0)
                * 1e9
                / frames.len() as f64;
            return Ok(Measured {
                scheduler,
                workers: ranks,
                threads,
                ranks,
                width,
                height,
                spp: 1,
                wall_ns: frames.iter().sum::<f64>() * 1e9,
                frame_ns: Some(median),
                busy_total_ns: busy,
                units: Vec::new(),
            });
        }
        let run = v.get("run").ok_or_else(|| bad(path, "no `run`"))?;
        let units: Vec<UnitRecord> = serde_json::from_value(
            run.get("units")
                .cloned()
                .ok_or_else(|| bad(path, "no `run.units`"))?,
        )
        .map_err(|e| crate::Error::Invalid(format!("{}: units: {e}", path.display())))?;
        let spp = num(prov, "spp_completed").or_else(|_| num(prov, "spp"))? as u32;
        let busy_total_ns = units.iter().map(|u| u.duration_ns() as f64).sum();
        Ok(Measured {
            busy_total_ns,
            scheduler,
            workers: if ranks > 1 || run.get("ranks").is_some() {
                ranks
            } else {
                threads
            },
            threads,
            ranks,
            width,
            height,
            spp,
            wall_ns: num(run, "wall_ns")?,
            frame_ns: None,
            units,
        })
    }

    /// Busy time per worker (ns), as `RunStats::busy_ns`.
    pub fn busy_ns(&self) -> Vec<f64> {
        let mut b = vec![0.0; self.workers.max(1)];
        for u in &self.units {
            if let Some(x) = b.get_mut(u.worker as usize) {
                *x += u.duration_ns() as f64;
            }
        }
        b
    }

    /// `max(busy) / mean(busy)` over the workers that can render.
    pub fn imbalance(&self, skip_master: bool) -> f64 {
        let b = self.busy_ns();
        let b = if skip_master && b.len() > 1 {
            &b[1..]
        } else {
            &b[..]
        };
        let mean = b.iter().sum::<f64>() / b.len().max(1) as f64;
        let max = b.iter().cloned().fold(0.0, f64::max);
        if mean > 0.0 { max / mean } else { 1.0 }
    }

    /// The sample passes the run rendered, in order: a pass ends when every pixel has
    /// been covered once (units sorted by start; passes do not overlap).
    pub fn passes(&self) -> Vec<u32> {
        let mut units: Vec<&UnitRecord> = self.units.iter().collect();
        units.sort_by_key(|u| (u.start_ns, u.worker));
        let total = self.width as u64 * self.height as u64;
        let (mut out, mut covered) = (Vec::new(), 0u64);
        for u in units {
            let px = match u.pixels {
                Some([a, b]) => b - a,
                None => u.rect.area(),
            };
            if covered == 0 {
                out.push((u.samples / px.max(1)) as u32);
            }
            covered += px;
            if covered >= total {
                covered = 0;
            }
        }
        if out.is_empty() {
            out.push(self.spp);
        }
        out
    }
}
