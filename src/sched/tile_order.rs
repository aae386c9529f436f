//! Tile grids and the order tiles are handed out in.
//!
//! Cycles' `TileManager` offers several tile orders (`render.tile_order`: centre,
//! left-to-right, …, and since 2.77 its default "Hilbert spiral"), because the order
//! decides both what the user sees first and how expensive tiles are spread over time:
//! a stack scheduler balances best when the costly tiles come first and cheap ones fill
//! the tail. Here: `scanline` (row-major), `spiral` (a square spiral from the centre tile
//! outwards, Cycles' centre-first idea) and `hilbert` (the Hilbert curve, which keeps
//! consecutive tiles adjacent, so neighbouring work shares caches).

use crate::film::Rect;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A tile size `W×H` in pixels, parsed from `"WxH"` (or a single `"N"` for `N×N`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TileSize {
    pub w: u32,
    pub h: u32,
}

impl Default for TileSize {
    /// 32×32: small enough for 64 tiles on a 256² image, large enough that per-tile
    /// overhead is noise (Cycles' CPU default was 64×64 for much larger images).
    fn default() -> Self {
        TileSize { w: 32, h: 32 }
    }
}

impl FromStr for TileSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parse = |t: &str| {
            t.trim()
                .parse::<u32>()
                .ok()
                .filter(|&v| v > 0)
                .ok_or_else(|| format!("tile size `{s}`: expected WxH with positive integers"))
        };
        match s.split_once(['x', 'X']) {
            Some((w, h)) => Ok(TileSize {
                w: parse(w)?,
                h: parse(h)?,
            }),
            None => {
                let n = parse(s)?;
                Ok(TileSize { w: n, h: n })
            }
        }
    }
}

impl fmt::Display for TileSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.w, self.h)
    }
}

/// Order in which tiles are handed out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TileOrder {
    /// Row-major, top-left first.
    Scanline,
    /// Square spiral from the centre tile outwards.
    Spiral,
    /// Hilbert curve over the tile grid.
    #[default]
    Hilbert,
}

impl fmt::Display for TileOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            TileOrder::Scanline => "scanline",
            TileOrder::Spiral => "spiral",
            TileOrder::Hilbert => "hilbert",
        })
    }
}

/// The image cut into `cols × rows` tiles of `tile` pixels (edge tiles are smaller).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileGrid {
    pub width: u32,
    pub height: u32,
    pub tile: TileSize,
    pub cols: u32,
    pub rows: u32,
}

impl TileGrid {
    pub fn new(width: u32, height: u32, tile: TileSize) -> TileGrid {
        let (tw, th) = (tile.w.max(1), tile.h.max(1));
        TileGrid {
            width,
            height,
            tile: TileSize { w: tw, h: th },
            cols: width.div_ceil(tw),
            rows: height.div_ceil(th),
        }
    }

    pub fn len(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The tile in column `tx`, row `ty`, clipped to the image.
    pub fn rect(&self, tx: u32, ty: u32) -> Rect {
        let x0 = tx * self.tile.w;
        let y0 = ty * self.tile.h;
        Rect::new(
            x0,
            y0,
            (x0 + self.tile.w).min(self.width),
            (y0 + self.tile.h).min(self.height),
        )
    }

    /// Every tile, in `order`.
    pub fn rects(&self, order: TileOrder) -> Vec<Rect> {
        self.order(order)
            .into_iter()
            .map(|(tx, ty)| self.rect(tx, ty))
            .collect()
    }

    /// Tile coordinates `(tx, ty)` in `order`: a permutation of the grid.
    pub fn order(&self, order: TileOrder) -> Vec<(u32, u32)> {
        let (c, r) = (self.cols, self.rows);
        let mut out = Vec::with_capacity(self.len());
        match order {
            TileOrder::Scanline => {
                for ty in 0..r {
                    for tx in 0..c {
                        out.push((tx, ty));
                    }
                }
            }
            TileOrder::Spiral => {
                // Walk right 1, down 1, left 2, up 2, right 3, … from the centre, keeping
                // the cells that fall inside the grid.
                let (mut x, mut y) = (((c as i64) - 1) / 2, ((r as i64) - 1) / 2);
                let inside = |x: i64, y: i64| x >= 0 && y >= 0 && x < c as i64 && y < r as i64;
                let dirs = [(1i64, 0i64), (0, 1), (-1, 0), (0, -1)];
                let (mut leg, mut d) = (1i64, 0usize);
                if !self.is_empty() {
                    out.push((x as u32, y as u32));
                }
                while out.len() < self.len() {
                    for _ in 0..2 {
                        for _ in 0..leg {
                            x += dirs[d].0;
                            y += dirs[d].1;
                            if inside(x, y) {
                                out.push((x as u32, y as u32));
                            }
                        }
                        d = (d + 1) % 4;
                    }
                    leg += 1;
                }
            }
            TileOrder::Hilbert => {
                let n = c.max(r).max(1).next_power_of_two();
                for i in 0..n as u64 * n as u64 {
                    let (x, y) = hilbert_d2xy(n, i);
                    if x < c && y < r {
                        out.push((x, y));
                    }
                }
            }
        }
        out
    }
}

/// Position of the `d`-th cell on the Hilbert curve filling an `n × n` grid (`n` a power
/// of two) — the classic iterative conversion (Warren, *Hacker's Delight*, §16).
pub fn hilbert_d2xy(n: u32, d: u64) -> (u32, u32) {
    let (mut x, mut y) = (0u64, 0u64);
    let mut t = d;
    let mut s = 1u64;
    while s < n as u64 {
        let rx = 1 & (t / 2);
        let ry = 1 & (t ^ rx);
        if ry == 0 {
            if rx == 1 {
                x = s - 1 - x;
                y = s - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        x += s * rx;
        y += s * ry;
        t /= 4;
        s *= 2;
    }
    (x as u32, y as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_tile_sizes() {
        assert_eq!("16x8".parse::<TileSize>(), Ok(TileSize { w: 16, h: 8 }));
        assert_eq!("12".parse::<TileSize>(), Ok(TileSize { w: 12, h: 12 }));
        assert!("0x8".parse::<TileSize>().is_err());
        assert!("ax8".parse::<TileSize>().is_err());
        assert!("".parse::<TileSize>().is_err());
    }

    #[test]
    fn every_order_is_a_permutation_covering_the_image() {
        for (w, h, t) in [(64, 48, 16), (100, 37, 32), (5, 90, 7), (1, 1, 32)] {
            let grid = TileGrid::new(w, h, TileSize { w: t, h: t });
            for order in [TileOrder::Scanline, TileOrder::Spiral, TileOrder::Hilbert] {
                let mut o = grid.order(order);
                assert_eq!(o.len(), grid.len(), "{order} {w}x{h}/{t}");
                o.sort();
                o.dedup();
                assert_eq!(o.len(), grid.len(), "{order}: duplicates");
                let area: u64 = grid.rects(order).iter().map(|r| r.area()).sum();
                assert_eq!(area, w as u64 * h as u64);
            }
        }
    }

    #[test]
    fn spiral_starts_at_centre_and_hilbert_steps_to_neighbours() {
        let grid = TileGrid::new(80, 80, TileSize { w: 16, h: 16 }); // 5 × 5
        assert_eq!(grid.order(TileOrder::Spiral)[0], (2, 2));
        assert_eq!(grid.order(TileOrder::Spiral)[1], (3, 2));
        let grid = TileGrid::new(128, 128, TileSize { w: 16, h: 16 }); // 8 × 8
        let h = grid.order(TileOrder::Hilbert);
        for pair in h.windows(2) {
            let dx = pair[0].0.abs_diff(pair[1].0);
            let dy = pair[0].1.abs_diff(pair[1].1);
            assert_eq!(dx + dy, 1, "{pair:?}");
        }
    }
}
