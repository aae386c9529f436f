//! Work units of the distributed schedulers: the same deterministic list on every rank.
//!
//! Not behind the `mpi` feature: the simulator (`crate::sim`) models these very lists and
//! row layouts, so a modelled run splits the image exactly as the real one does.

use crate::film::Rect;

/// `--job rows:N`, `--job tile:WxH` or `--job guided[:MIN]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum JobShape {
    Rows(u32),
    Tile(u32, u32),
    /// ptlab's tail-aware job list ([`crate::sched::guided`]): OpenMP guided sizes over
    /// the scanline pixels, at most one row, at least `min` pixels, for `workers`
    /// rendering ranks. 0 in either field: not resolved yet (`--job guided` leaves both,
    /// `guided:MIN` the workers); [`JobShape::resolve`] fills them at the start of a
    /// render, and a checkpoint records the resolved shape.
    Guided {
        min: u32,
        workers: u32,
    },
}

impl JobShape {
    /// The shape with a guided list's open parameters filled: MIN from the rank's
    /// `threads` and its `task_px`-pixel render tasks ([`crate::sched::guided::default_min`]:
    /// threads × task px), the workers from the rendering ranks. Other shapes are returned
    /// as they are.
    pub fn resolve(self, workers: u32, threads: usize, task_px: u32) -> JobShape {
        match self {
            JobShape::Guided { min, workers: w } => {
                let (min, workers) =
                    crate::sched::guided::resolve((min, w), workers, threads, task_px);
                JobShape::Guided { min, workers }
            }
            s => s,
        }
    }

    /// Whether a checkpoint whose jobs have shape `saved` (resolved) can be resumed by a
    /// command asking for `self`: the same shape, or for a guided list the same MIN where
    /// the command gives one. The workers are the checkpoint's (its job ids refer to its
    /// list), whatever the resuming rank count.
    pub fn resumes(self, saved: JobShape) -> bool {
        match (self, saved) {
            (JobShape::Guided { min, workers }, JobShape::Guided { min: m, workers: w }) => {
                (min == 0 || min == m) && (workers == 0 || workers == w)
            }
            (a, b) => a == b,
        }
    }
}

impl std::str::FromStr for JobShape {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected `rows:N`, `tile:WxH` or `guided[:MIN]`, got `{s}`");
        if s == "guided" {
            return Ok(JobShape::Guided { min: 0, workers: 0 });
        }
        let (kind, v) = s.split_once(':').ok_or_else(bad)?;
        match kind {
            "rows" => {
                let n: u32 = v.parse().map_err(|_| bad())?;
                if n == 0 {
                    return Err("rows:N needs N ≥ 1".into());
                }
                Ok(JobShape::Rows(n))
            }
            "tile" => {
                let (w, h) = v.split_once(['x', 'X']).ok_or_else(bad)?;
                let (w, h): (u32, u32) =
                    (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
                if w == 0 || h == 0 {
                    return Err("tile:WxH needs W, H ≥ 1".into());
                }
                Ok(JobShape::Tile(w, h))
            }
            "guided" => {
                let min: u32 = v.parse().map_err(|_| bad())?;
                if min == 0 {
                    return Err("guided:MIN needs MIN ≥ 1 (pixels)".into());
                }
                Ok(JobShape::Guided { min, workers: 0 })
            }
            _ => Err(bad()),
        }
    }
}

impl std::fmt::Display for JobShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobShape::Rows(n) => write!(f, "rows:{n}"),
            JobShape::Tile(w, h) => write!(f, "tile:{w}x{h}"),
            JobShape::Guided { min: 0, .. } => write!(f, "guided"),
            JobShape::Guided { min, workers: 0 } => write!(f, "guided:{min}"),
            JobShape::Guided { min, workers } => write!(f, "guided:{min} ({workers} workers)"),
        }
    }
}

impl JobShape {
    /// The jobs covering a `width × height` image, in scanline order. A guided shape must
    /// be resolved ([`JobShape::resolve`]; an open field counts as 1).
    pub fn split(self, width: u32, height: u32) -> Vec<Rect> {
        let (tw, th) = match self {
            JobShape::Rows(n) => (width, n.max(1)),
            JobShape::Tile(w, h) => (w.max(1), h.max(1)),
            JobShape::Guided { min, workers } => {
                return crate::sched::guided::jobs(width, height, workers, min);
            }
        };
        let mut out = Vec::new();
        for y in (0..height).step_by(th as usize) {
            for x in (0..width).step_by(tw as usize) {
                out.push(Rect::new(x, y, (x + tw).min(width), (y + th).min(height)));
            }
        }
        out
    }
}

/// Which image rows each rank renders (`mpi-static-rows --rows`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RowLayout {
    /// Row `y` on rank `y mod ranks` (CyclesPhi's interactive mode).
    Interleaved,
    /// One contiguous band per rank ([`static_bands`]).
    Contiguous,
}

impl std::str::FromStr for RowLayout {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "interleaved" => Ok(RowLayout::Interleaved),
            "contiguous" => Ok(RowLayout::Contiguous),
            _ => Err(format!(
                "--rows must be `interleaved` or `contiguous`, not `{s}`"
            )),
        }
    }
}

impl RowLayout {
    pub fn name(self) -> &'static str {
        match self {
            RowLayout::Interleaved => "interleaved",
            RowLayout::Contiguous => "contiguous",
        }
    }

    /// The image rows of `rank` of `ranks`, in order.
    pub fn rows(self, height: u32, rank: u32, ranks: u32) -> Vec<u32> {
        match self {
            RowLayout::Interleaved => (rank..height).step_by(ranks.max(1) as usize).collect(),
            RowLayout::Contiguous => {
                let b = static_bands(1, height, ranks)[rank as usize];
                (b.y0..b.y1).collect()
            }
        }
    }
}

/// Contiguous row bands, one per rank, as equal as possible (`mpi-static-rows --rows
/// contiguous`).
pub fn static_bands(width: u32, height: u32, ranks: u32) -> Vec<Rect> {
    (0..ranks)
        .map(|r| {
            let y0 = (height as u64 * r as u64 / ranks as u64) as u32;
            let y1 = (height as u64 * (r as u64 + 1) / ranks as u64) as u32;
            Rect::new(0, y0, width, y1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_cover_the_image_exactly_once() {
        for shape in [
            JobShape::Rows(3),
            JobShape::Tile(7, 5),
            JobShape::Tile(64, 64),
        ] {
            let jobs = shape.split(30, 17);
            let mut seen = vec![0u8; 30 * 17];
            for r in &jobs {
                for y in r.y0..r.y1 {
                    for x in r.x0..r.x1 {
                        seen[(y * 30 + x) as usize] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{shape}");
        }
        let bands = static_bands(10, 7, 3);
        assert_eq!(bands.iter().map(|b| b.height()).sum::<u32>(), 7);
        assert_eq!("tile:16x8".parse::<JobShape>(), Ok(JobShape::Tile(16, 8)));
        assert!("rows:0".parse::<JobShape>().is_err());
        // Guided: parsed open, resolved from the ranks and threads, resumable by a command
        // with the same MIN (or none) on any rank count.
        let g: JobShape = "guided".parse().unwrap();
        let r = g.resolve(3, 2, 16);
        // MIN follows the task size: threads × task px.
        assert_eq!(g.resolve(3, 2, 1), JobShape::Guided { min: 2, workers: 3 });
        assert_eq!(
            r,
            JobShape::Guided {
                min: 32,
                workers: 3
            }
        );
        assert!(g.resumes(r) && "guided:32".parse::<JobShape>().unwrap().resumes(r));
        assert!(!"guided:16".parse::<JobShape>().unwrap().resumes(r));
        assert!(!JobShape::Rows(1).resumes(r) && !g.resumes(JobShape::Rows(1)));
        assert!("guided:0".parse::<JobShape>().is_err());
        let jobs = r.split(30, 17);
        assert_eq!(jobs.iter().map(|j| j.area()).sum::<u64>(), 30 * 17);
    }
}
