//! Where the render time goes in the image: a per-pixel cost density measured from a real
//! render's `--stats` trace (`docs/stats-format.md`), integrated over any rectangle in O(1)
//! and rescaled to another resolution, sample count and core speed.
//!
//! Assumptions (stated, and what the validation tests): the cost of a sample depends on
//! where in the image it lands, not on its index, so a unit's cost is linear in its
//! samples per pixel; at another resolution a pixel costs what the measured pixel at the
//! same image position cost (the scene and camera are the same, so the same rays are
//! traced; cache effects of the resolution are ignored); a faster core divides every cost.
//! Inside a unit the measured time is spread evenly over the unit's pixels, so the map's
//! resolution is the trace's unit size — take it from a fine-grained scheduler
//! (`dynamic-pixels --chunk 16`, `tile-stack --tile 16`).

use crate::film::Rect;
use crate::sched::UnitRecord;

/// Per-pixel cost of `spp` samples, as a summed-area table (exact rectangle integrals of a
/// piecewise-constant density, bilinear between pixel corners).
#[derive(Clone, Debug)]
pub struct CostMap {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel the costs are for.
    pub spp: u32,
    /// `(width + 1) × (height + 1)` prefix sums, ns.
    sat: Vec<f64>,
}

impl CostMap {
    /// A map from per-pixel costs (`width × height`, row-major, ns for `spp` samples).
    pub fn from_pixels(width: u32, height: u32, spp: u32, cost: &[f64]) -> crate::Result<Self> {
        let (w, h) = (width as usize, height as usize);
        if w == 0 || h == 0 || cost.len() != w * h || spp == 0 {
            return Err(crate::Error::Invalid(format!(
                "cost map: {} costs for a {width}×{height} image at {spp} spp",
                cost.len()
            )));
        }
        if let Some(bad) = cost.iter().position(|c| !c.is_finite() || *c < 0.0) {
            return Err(crate::Error::Invalid(format!(
                "cost map: pixel {bad} has cost {} (expected finite, ≥ 0)",
                cost[bad]
            )));
        }
        let mut sat = vec![0f64; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0.0;
            for x in 0..w {
                row += cost[y * w + x];
                sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + row;
            }
        }
        Ok(CostMap {
            width,
            height,
            spp,
            sat,
        })
    }

    /// Every pixel costs `ns` for `spp` samples (the closed-form tests' map).
    pub fn uniform(width: u32, height: u32, spp: u32, ns: f64) -> crate::Result<Self> {
        Self::from_pixels(width, height, spp, &vec![ns; (width * height) as usize])
    }

    /// A map from a trace's units (every pass's, so `spp` is the run's total): each unit's
    /// duration spread evenly over its pixels (its linear pixel range when it has one).
    pub fn from_units(
        width: u32,
        height: u32,
        spp: u32,
        units: &[UnitRecord],
    ) -> crate::Result<Self> {
        let w = width as u64;
        let mut cost = vec![0f64; (width * height) as usize];
        for (i, u) in units.iter().enumerate() {
            let r = u.rect;
            if r.x1 > width || r.y1 > height || r.x0 >= r.x1 || r.y0 >= r.y1 {
                return Err(crate::Error::Invalid(format!(
                    "cost map: unit {i} rectangle {r:?} is outside the {width}×{height} image"
                )));
            }
            let d = u.duration_ns() as f64;
            match u.pixels {
                Some([first, end]) if end > first && end <= w * height as u64 => {
                    let per = d / (end - first) as f64;
                    for p in first..end {
                        cost[p as usize] += per;
                    }
                }
                Some(_) => {
                    return Err(crate::Error::Invalid(format!(
                        "cost map: unit {i} has a bad pixel range {:?}",
                        u.pixels
                    )));
                }
                None => {
                    let per = d / r.area() as f64;
                    for y in r.y0..r.y1 {
                        for x in r.x0..r.x1 {
                            cost[(y as u64 * w + x as u64) as usize] += per;
                        }
                    }
                }
            }
        }
        Self::from_pixels(width, height, spp, &cost)
    }

    /// ∫ cost over `[0, x] × [0, y]` for real `x ∈ [0, width]`, `y ∈ [0, height]`.
    fn prefix(&self, x: f64, y: f64) -> f64 {
        let (w, h) = (self.width as usize, self.height as usize);
        let x = x.clamp(0.0, w as f64);
        let y = y.clamp(0.0, h as f64);
        let i = (x.floor() as usize).min(w - 1);
        let j = (y.floor() as usize).min(h - 1);
        let (fx, fy) = (x - i as f64, y - j as f64);
        let s = |a: usize, b: usize| self.sat[b * (w + 1) + a];
        let top = s(i, j) * (1.0 - fx) + s(i + 1, j) * fx;
        let bottom = s(i, j + 1) * (1.0 - fx) + s(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Cost (ns, at `spp`) of the region `[x0, x1) × [y0, y1)` in this map's pixels.
    pub fn region_ns(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        self.prefix(x1, y1) - self.prefix(x0, y1) - self.prefix(x1, y0) + self.prefix(x0, y0)
    }

    /// The whole image's cost, ns at `spp`.
    pub fn total_ns(&self) -> f64 {
        *self.sat.last().unwrap_or(&0.0)
    }
}

/// A [`CostMap`] seen at another resolution and core speed: the cost of any rectangle of
/// the target image for one sample per pixel.
#[derive(Clone, Debug)]
pub struct Costs {
    pub map: CostMap,
    pub width: u32,
    pub height: u32,
    /// Ratio of the target core's speed to the core the map was measured on.
    pub speed: f64,
    sx: f64,
    sy: f64,
    /// Converts map ns at `map.spp` into target ns per sample per pixel.
    scale: f64,
}

impl Costs {
    pub fn new(map: CostMap, width: u32, height: u32, speed: f64) -> crate::Result<Self> {
        if width == 0 || height == 0 || !(speed > 0.0 && speed.is_finite()) {
            return Err(crate::Error::Invalid(format!(
                "cost model: target {width}×{height} at speed {speed} (expected a non-empty \
                 image and a positive speed)"
            )));
        }
        let sx = map.width as f64 / width as f64;
        let sy = map.height as f64 / height as f64;
        // A target pixel covers sx·sy map pixels' area, so it costs 1/(sx·sy) of that.
        let scale = 1.0 / (sx * sy * map.spp as f64 * speed);
        Ok(Costs {
            map,
            width,
            height,
            speed,
            sx,
            sy,
            scale,
        })
    }

    /// Cost (ns) of rendering `rect` of the target image at one sample per pixel.
    pub fn rect_ns(&self, r: Rect) -> f64 {
        self.map.region_ns(
            r.x0 as f64 * self.sx,
            r.y0 as f64 * self.sy,
            r.x1 as f64 * self.sx,
            r.y1 as f64 * self.sy,
        ) * self.scale
    }

    /// Cost (ns, one sample per pixel) of the row-major pixel range `[first, end)`.
    pub fn span_ns(&self, first: u64, end: u64) -> f64 {
        let w = self.width as u64;
        let mut total = 0.0;
        let mut p = first;
        while p < end {
            let (x, y) = (p % w, p / w);
            let n = (w - x).min(end - p);
            total += self.rect_ns(Rect::new(x as u32, y as u32, (x + n) as u32, y as u32 + 1));
            p += n;
        }
        total
    }

    /// The whole target image, ns per sample per pixel.
    pub fn total_ns(&self) -> f64 {
        self.rect_ns(Rect::new(0, 0, self.width, self.height))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rectangle integrals of the summed-area table equal direct sums, at pixel corners
    /// and (by bilinearity) at fractional corners of a piecewise-constant density.
    #[test]
    fn region_integrals_are_exact() {
        let (w, h) = (5u32, 3u32);
        let cost: Vec<f64> = (0..15).map(|i| (i * 7 % 11) as f64).collect();
        let m = CostMap::from_pixels(w, h, 1, &cost).unwrap();
        let direct = |x0: usize, y0: usize, x1: usize, y1: usize| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .map(|(x, y)| cost[y * 5 + x])
                .sum::<f64>()
        };
        assert!((m.region_ns(1.0, 0.0, 4.0, 2.0) - direct(1, 0, 4, 2)).abs() < 1e-9);
        assert!((m.total_ns() - cost.iter().sum::<f64>()).abs() < 1e-9);
        // Half of pixel (2,1) only.
        assert!((m.region_ns(2.0, 1.0, 2.5, 2.0) - cost[7] * 0.5).abs() < 1e-9);
    }

    /// Doubling the resolution keeps the image's cost per sample per pixel × pixels: the
    /// total quadruples, as four target pixels cover each measured one.
    #[test]
    fn rescaling_preserves_cost_per_pixel() {
        let m = CostMap::uniform(4, 4, 8, 80.0).unwrap(); // 10 ns per sample
        let c = Costs::new(m, 8, 8, 2.0).unwrap();
        assert!((c.rect_ns(Rect::new(0, 0, 1, 1)) - 5.0).abs() < 1e-9);
        assert!((c.rect_ns(Rect::new(0, 0, 8, 8)) - 320.0).abs() < 1e-9);
        assert!((c.span_ns(6, 11) - 25.0).abs() < 1e-9);
    }
}
