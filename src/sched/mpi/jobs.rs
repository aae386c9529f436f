//! Work units of the distributed schedulers: the same deterministic list on every rank.

use crate::film::Rect;

/// `--job rows:N` or `--job tile:WxH`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum JobShape {
    Rows(u32),
    Tile(u32, u32),
}

impl std::str::FromStr for JobShape {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("expected `rows:N` or `tile:WxH`, got `{s}`");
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
            _ => Err(bad()),
        }
    }
}

impl std::fmt::Display for JobShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobShape::Rows(n) => write!(f, "rows:{n}"),
            JobShape::Tile(w, h) => write!(f, "tile:{w}x{h}"),
        }
    }
}

/// The jobs covering a `width × height` image, in scanline order.
pub fn split(width: u32, height: u32, shape: JobShape) -> Vec<Rect> {
    let (tw, th) = match shape {
        JobShape::Rows(n) => (width, n),
        JobShape::Tile(w, h) => (w, h),
    };
    let mut out = Vec::new();
    for y in (0..height).step_by(th as usize) {
        for x in (0..width).step_by(tw as usize) {
            out.push(Rect::new(x, y, (x + tw).min(width), (y + th).min(height)));
        }
    }
    out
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
            let jobs = split(30, 17, shape);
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
    }
}
