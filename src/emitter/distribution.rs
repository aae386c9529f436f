//! Sampling distributions for emitters: a discrete (piecewise-constant 1D) distribution
//! given by a normalised CDF, and a 2D piecewise-**bilinear** distribution on `[0, 1]²`.
//!
//! The bilinear one reproduces the *density* of Mitsuba's `Hierarchical2D` warp used by
//! `envmap` (a function on `[0,1]²` that bilinearly interpolates the input grid, with the
//! grid's vertices on the domain's corners and edges), so that MIS weights and variance
//! match Mitsuba's; the mapping from the unit square is a guided two-level discrete choice
//! of a cell and Mitsuba's in-cell `square_to_bilinear`, rather than Hierarchical2D's
//! MIP-map descent (one scattered read per level), so individual samples differ while the
//! density is the same (issue #15: the marginal–conditional inversion this replaced spent
//! 11 % of large-mesh's render in its binary searches).

use serde::{Deserialize, Serialize};

/// Samples an index from a normalised cumulative distribution (`cdf.last() == 1`) and
/// returns it with the re-used uniform variate (Mitsuba's
/// `DiscreteDistribution::sample_reuse`): the first `i` with `u < cdf[i]`, then
/// `(u − cdf[i−1]) / (cdf[i] − cdf[i−1])`.
#[inline]
pub fn sample_cdf_reuse(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len();
    let i = cdf.partition_point(|&c| c <= u).min(n - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let width = cdf[i] - lo;
    let r = if width > 0.0 { (u - lo) / width } else { 0.0 };
    (i, r.clamp(0.0, 1.0 - f32::EPSILON / 2.0))
}

/// Where in a normalised CDF a variate falls, found by a guide table (the "cutpoint"
/// method, Chen & Asau 1974; pbrt-v3's `Distribution1D` is the unguided form): a variate
/// `u` falls in bucket `k = ⌊u · G⌋` (in f32, clamped to `G − 1`), and `guide[k]`,
/// `guide[k + 1]` bound the answer for every variate of that bucket ([`guide_table`]), so a
/// binary search of that short range replaces one of the whole CDF. The answer is
/// [`sample_cdf_reuse`]'s exactly, only reached with one or two cache lines instead of
/// `log₂ n` scattered ones.
#[inline]
fn guided_search(cdf: &[f32], guide: &[u32], u: f32) -> usize {
    let g = guide.len() - 1;
    // Through `u32`: a saturating f32 → u64 conversion costs twice the instructions.
    let k = ((u * g as f32) as u32 as usize).min(g - 1);
    let (lo, hi) = (guide[k] as usize, guide[k + 1] as usize);
    lo + cdf[lo..hi].partition_point(|&c| c <= u)
}

/// Normalised running sums of `mass` (accumulated in f64, last entry exactly 1; all zero
/// when nothing has mass) and their guide table of `buckets + 1` entries.
fn cdf_and_guide(mass: &[f64], buckets: usize) -> (Vec<f32>, Vec<u32>) {
    let total: f64 = mass.iter().sum();
    let mut acc = 0.0f64;
    let mut cdf: Vec<f32> = mass
        .iter()
        .map(|&m| {
            acc += m;
            if total > 0.0 {
                (acc / total) as f32
            } else {
                0.0
            }
        })
        .collect();
    if total > 0.0
        && let Some(last) = cdf.last_mut()
    {
        *last = 1.0;
    }
    let guide = guide_table(&cdf, buckets);
    (cdf, guide)
}

/// The guide table of `buckets + 1` entries of a normalised CDF ([`guided_search`]).
///
/// Entry `k < G` is [`sample_cdf_reuse`]'s index for the *smallest* f32 variate that
/// [`guided_search`] puts in bucket `k` (found from `k / G` by stepping ulps with the
/// query's own expression `⌊u · G⌋`, so that rounding cannot put a variate outside its
/// bucket's range); entry `G` is the last index. The index is monotone in the variate, so
/// every variate of bucket `k` has its answer in `guide[k] ..= guide[k + 1]`, and the
/// search needs no fix-up step (issue #15: the two fix-up loops of the previous table,
/// built from `k / G` alone, were a quarter of an envmap sample's two searches).
pub(crate) fn guide_table(cdf: &[f32], buckets: usize) -> Vec<u32> {
    let n = cdf.len();
    let gf = buckets as f32;
    let bucket = |u: f32| ((u * gf) as u32 as usize).min(buckets - 1);
    let index = |u: f32| cdf.partition_point(|&c| c <= u).min(n - 1) as u32;
    (0..=buckets)
        .map(|k| {
            if k == buckets {
                return (n - 1) as u32;
            }
            // The smallest non-negative f32 `u` with `bucket(u) ≥ k`.
            let mut u = k as f32 / gf;
            while u > 0.0 && bucket(u) >= k {
                u = f32::from_bits(u.to_bits() - 1);
            }
            while bucket(u) < k {
                u = f32::from_bits(u.to_bits() + 1);
            }
            index(u)
        })
        .collect()
}

/// [`sample_cdf_reuse`] through the CDF's guide table ([`guide_table`], [`guided_search`]):
/// the same index and re-used variate, bit for bit, found in O(1) expected reads instead
/// of a binary search of the whole CDF.
#[inline]
pub(crate) fn sample_cdf_reuse_guided(cdf: &[f32], guide: &[u32], u: f32) -> (usize, f32) {
    let i = guided_search(cdf, guide, u);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let width = cdf[i] - lo;
    let r = if width > 0.0 { (u - lo) / width } else { 0.0 };
    (i, r.clamp(0.0, 1.0 - f32::EPSILON / 2.0))
}

/// Piecewise-bilinear density on `[0, 1]²` through `nx × ny` non-negative vertex values.
///
/// The density is Mitsuba's `Hierarchical2D` one (see the module note); the *mapping* from
/// the unit square is a two-level discrete choice followed by Mitsuba's in-cell
/// `warp::square_to_bilinear`: `u₁` picks a row strip of cells by its mass, `u₀` a cell of
/// that strip by its mass (both through guided CDFs, [`guided_search`], re-using the
/// variates), and the re-used variates place the point inside the cell with the cell's own
/// bilinear density. Strip × cell × in-cell density is the bilinear function divided by its
/// integral, so [`Self::eval`] is the density of [`Self::sample`]. The mapping is monotone
/// in each variate (a strip, then a cell, is an interval of the variate), so stratified and
/// low-discrepancy points stay stratified over the map, as with the marginal–conditional
/// inversion this replaces; it reads the guide, CDF and vertex entries of one strip (a few
/// cache lines) where that inversion binary-searched two rows of running integrals.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bilinear2D {
    nx: usize,
    ny: usize,
    /// Vertex values, row-major (`ny` rows of `nx` values).
    f: Vec<f32>,
    /// Normalised CDF over the `ny − 1` strips of cells (strip `j` between rows `j`, `j+1`).
    strip_cdf: Vec<f32>,
    strip_guide: Vec<u32>,
    /// Per strip, the normalised CDF over its `nx − 1` cells (`(nx − 1)(ny − 1)` entries).
    cell_cdf: Vec<f32>,
    /// Per strip, the guide table of its cell CDF ([`Self::cell_buckets`] + 1 entries).
    cell_guide: Vec<u32>,
    /// Integral of the bilinear function over `[0, 1]²` (zero: nothing to sample).
    norm: f32,
}

/// Solves `a t² / 2 + b t = r` for `t ∈ [0, 1]` where `a` is the slope and `b` the start
/// value of a non-negative linear density on the unit interval and `r` its partial
/// integral (numerically stable root).
#[inline(always)]
fn invert_linear(f0: f32, f1: f32, r: f32) -> f32 {
    let a = f1 - f0;
    let disc = (f0 * f0 + 2.0 * a * r).max(0.0);
    let denom = f0 + disc.sqrt();
    let t = if denom > 0.0 { 2.0 * r / denom } else { 0.0 };
    t.clamp(0.0, 1.0)
}

/// Mitsuba's `warp::square_to_bilinear` (`include/mitsuba/core/warp.h`): a point of the unit
/// square with the density bilinear through corner values `v00, v10, v01, v11` (x then y),
/// by inverting the marginal in y and then the conditional in x, each linear.
#[inline(always)]
pub(crate) fn square_to_bilinear(v00: f32, v10: f32, v01: f32, v11: f32, u: [f32; 2]) -> [f32; 2] {
    let (r0, r1) = (v00 + v10, v01 + v11);
    let y = invert_linear(r0, r1, u[1] * 0.5 * (r0 + r1));
    let c0 = v00 + (v01 - v00) * y;
    let c1 = v10 + (v11 - v10) * y;
    let x = invert_linear(c0, c1, u[0] * 0.5 * (c0 + c1));
    [x, y]
}

impl Bilinear2D {
    /// Builds from `nx × ny` (both ≥ 2) non-negative vertex values, row-major.
    pub fn new(nx: usize, ny: usize, f: Vec<f32>) -> Bilinear2D {
        assert!(
            nx >= 2 && ny >= 2 && f.len() == nx * ny,
            "Bilinear2D needs a grid of at least 2×2"
        );
        // Negative (or NaN) values are no density: clamped once, so that the cell masses
        // sampled and the density evaluated are of the same function (`sin θ` of the last
        // row is −8.7e−8 in f32, which made it negative there).
        let f: Vec<f32> = f.into_iter().map(|x| x.max(0.0)).collect();
        let (cx, cy) = (nx - 1, ny - 1);
        let at = |x: usize, y: usize| f[y * nx + x] as f64;
        let buckets = Self::cell_buckets(cx);
        let mut strip_mass = Vec::with_capacity(cy);
        let mut cell_cdf = Vec::with_capacity(cx * cy);
        let mut cell_guide = Vec::with_capacity((buckets + 1) * cy);
        let mut cells = vec![0.0f64; cx];
        for y in 0..cy {
            for (x, m) in cells.iter_mut().enumerate() {
                *m = at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1);
            }
            strip_mass.push(cells.iter().sum::<f64>());
            let (cdf, guide) = cdf_and_guide(&cells, buckets);
            cell_cdf.extend(cdf);
            cell_guide.extend(guide);
        }
        let (strip_cdf, strip_guide) = cdf_and_guide(&strip_mass, Self::cell_buckets(cy));
        // Each cell integrates to the mean of its corners times its area 1/(cx·cy).
        let norm = strip_mass.iter().sum::<f64>() / (4 * cx * cy) as f64;
        Bilinear2D {
            nx,
            ny,
            f,
            strip_cdf,
            strip_guide,
            cell_cdf,
            cell_guide,
            norm: norm as f32,
        }
    }

    /// Guide buckets of a CDF over `n` entries: one per four entries, so a bucket's range
    /// is about one cache line of the CDF.
    fn cell_buckets(n: usize) -> usize {
        n.div_ceil(4)
    }

    /// Normalised density at `p ∈ [0, 1]²`.
    #[inline]
    pub fn eval(&self, p: [f32; 2]) -> f32 {
        if self.norm.is_nan() || self.norm <= 0.0 {
            return 0.0;
        }
        let cx = (self.nx - 1) as f32;
        let cy = (self.ny - 1) as f32;
        let x = (p[0].clamp(0.0, 1.0) * cx).min(cx);
        let y = (p[1].clamp(0.0, 1.0) * cy).min(cy);
        let ix = (x as usize).min(self.nx - 2);
        let iy = (y as usize).min(self.ny - 2);
        let (tx, ty) = (x - ix as f32, y - iy as f32);
        let at = |i: usize, j: usize| self.f[j * self.nx + i];
        let v0 = at(ix, iy) * (1.0 - tx) + at(ix + 1, iy) * tx;
        let v1 = at(ix, iy + 1) * (1.0 - tx) + at(ix + 1, iy + 1) * tx;
        (v0 * (1.0 - ty) + v1 * ty) / self.norm
    }

    /// The density's value at each grid vertex (row-major, the function over its
    /// integral; all zero when there is nothing to sample): bilinear interpolation of these
    /// is [`Self::eval`], which lets a caller keep them beside its own per-vertex data and
    /// blend both in one lookup (`envmap`).
    pub fn vertex_densities(&self) -> Vec<f32> {
        let ok = self.norm > 0.0 && self.norm.is_finite();
        self.f
            .iter()
            .map(|&v| if ok { v / self.norm } else { 0.0 })
            .collect()
    }

    /// Maps a uniform `u ∈ [0,1)²` to a point with density [`Self::eval`]; returns the point
    /// and its density, or `None` for an all-zero function.
    pub fn sample(&self, u: [f32; 2]) -> Option<([f32; 2], f32)> {
        let (i, j, [s, t]) = self.sample_cell(u)?;
        let (cx, cy) = (self.nx - 1, self.ny - 1);
        let p = [
            ((i as f32 + s) / cx as f32).min(1.0),
            ((j as f32 + t) / cy as f32).min(1.0),
        ];
        let pdf = self.eval(p);
        if pdf > 0.0 { Some((p, pdf)) } else { None }
    }

    /// [`Self::sample`]'s choice before it is mapped to `[0, 1]²`: the cell `(i, j)` (cell
    /// `i` of strip `j`, between vertices `i, i + 1` and rows `j, j + 1`) and the position
    /// `(s, t) ∈ [0, 1]²` inside it; the point is `((i + s) / (nx − 1), (j + t) / (ny − 1))`.
    /// `None` for an all-zero function. Inlined into its one hot caller (`envmap`'s
    /// `sample`), which then reads the cell and the in-cell position from registers.
    ///
    /// The body is the four [`CellWalk`] stages in a row, the steps a batch
    /// (`Envmap::sample_many`) takes over all its lanes one stage at a time, so both give the
    /// same bits by construction.
    #[inline(always)]
    pub fn sample_cell(&self, u: [f32; 2]) -> Option<(usize, usize, [f32; 2])> {
        if !self.can_sample() {
            return None;
        }
        let mut w = self.walk_strip(u);
        self.walk_guide(&mut w);
        self.walk_cell(&mut w);
        Some((w.i as usize, w.j as usize, self.walk_in_cell(&w)))
    }

    /// Whether there is a density to sample (a positive, finite-or-infinite integral).
    #[inline(always)]
    pub fn can_sample(&self) -> bool {
        !(self.norm.is_nan() || self.norm <= 0.0)
    }

    /// Stage 1 of [`Self::sample_cell`]: the strip by `u₁` (a small CDF, cache-resident)
    /// and the guide bucket of `u₀` in that strip's cell guide, whose entry
    /// [`Self::walk_guide`] reads next ([`CellWalk::guide_entry`]).
    #[inline(always)]
    pub fn walk_strip(&self, u: [f32; 2]) -> CellWalk {
        let j = guided_search(&self.strip_cdf, &self.strip_guide, u[1]);
        let ry = reuse_variate(&self.strip_cdf, j, u[1]);
        // `guided_search`'s bucket over a guide of `buckets + 1` entries.
        let g = Self::cell_buckets(self.nx - 1);
        let k = ((u[0] * g as f32) as u32 as usize).min(g - 1);
        CellWalk {
            u0: u[0],
            j: j as u32,
            ry,
            lo: (j * (g + 1) + k) as u32,
            hi: 0,
            i: 0,
            rx: 0.0,
        }
    }

    /// Stage 2: the guide entries of the bucket, i.e. the range of the strip's cell CDF
    /// that holds the answer (`lo..hi`, offsets in the strip's CDF).
    #[inline(always)]
    pub fn walk_guide(&self, w: &mut CellWalk) {
        let g = w.lo as usize;
        w.lo = self.cell_guide[g];
        w.hi = self.cell_guide[g + 1];
    }

    /// Stage 3: the cell within the guide's range and the re-used variate in x.
    #[inline(always)]
    pub fn walk_cell(&self, w: &mut CellWalk) {
        let cx = self.nx - 1;
        let j = w.j as usize;
        let cdf = &self.cell_cdf[j * cx..(j + 1) * cx];
        let (lo, hi) = (w.lo as usize, w.hi as usize);
        let i = lo + cdf[lo..hi].partition_point(|&c| c <= w.u0);
        w.rx = reuse_variate(cdf, i, w.u0);
        w.i = i as u32;
    }

    /// Stage 4: the in-cell position, by Mitsuba's `square_to_bilinear` of the cell's
    /// corner values.
    #[inline(always)]
    pub fn walk_in_cell(&self, w: &CellWalk) -> [f32; 2] {
        let (i, j) = (w.i as usize, w.j as usize);
        let row0 = &self.f[j * self.nx + i..j * self.nx + i + 2];
        let row1 = &self.f[(j + 1) * self.nx + i..(j + 1) * self.nx + i + 2];
        square_to_bilinear(row0[0], row0[1], row1[0], row1[1], [w.rx, w.ry])
    }

    /// The cell's corner values `v00, v10, v01, v11` that stage 4 warps with
    /// ([`square_to_bilinear`]), for a caller that runs stage 4 itself across lanes.
    #[inline(always)]
    pub fn walk_corners(&self, w: &CellWalk) -> [f32; 4] {
        let (i, j) = (w.i as usize, w.j as usize);
        let row0 = &self.f[j * self.nx + i..j * self.nx + i + 2];
        let row1 = &self.f[(j + 1) * self.nx + i..(j + 1) * self.nx + i + 2];
        [row0[0], row0[1], row1[0], row1[1]]
    }

    /// What stage 2 reads after stage 1: the guide entry of the walk's bucket.
    #[inline(always)]
    pub fn guide_entry(&self, w: &CellWalk) -> *const u32 {
        self.cell_guide.as_ptr().wrapping_add(w.lo as usize)
    }

    /// What stage 3 reads after stage 2: the first and last CDF entries of the range.
    #[inline(always)]
    pub fn cdf_range(&self, w: &CellWalk) -> [*const f32; 2] {
        let row = self
            .cell_cdf
            .as_ptr()
            .wrapping_add(w.j as usize * (self.nx - 1));
        [
            row.wrapping_add(w.lo as usize),
            row.wrapping_add(w.hi as usize),
        ]
    }

    /// What stage 4 reads after stage 3: the cell's first vertex in each of its two rows.
    #[inline(always)]
    pub fn cell_corners(&self, w: &CellWalk) -> [*const f32; 2] {
        let v = self
            .f
            .as_ptr()
            .wrapping_add(w.j as usize * self.nx + w.i as usize);
        [v, v.wrapping_add(self.nx)]
    }
}

/// Mitsuba's `sample_reuse` rescaling of the variate `u` that chose interval `i` of `cdf`.
#[inline(always)]
fn reuse_variate(cdf: &[f32], i: usize, u: f32) -> f32 {
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let width = cdf[i] - lo;
    let r = if width > 0.0 { (u - lo) / width } else { 0.0 };
    r.clamp(0.0, 1.0 - f32::EPSILON / 2.0)
}

/// One lane of [`Bilinear2D::sample_cell`] between its stages. A batch runs each stage over
/// all its lanes before the next, prefetching what the next stage reads
/// ([`Bilinear2D::guide_entry`], [`Bilinear2D::cdf_range`], [`Bilinear2D::cell_corners`]):
/// a lane's three dependent reads (guide, CDF, vertices) then overlap with the other lanes'
/// instead of stalling one after another (issue #15: an envmap sample waited on these
/// misses, 26 % of `bunny_envmap`'s render).
#[derive(Clone, Copy, Debug, Default)]
pub struct CellWalk {
    u0: f32,
    /// The strip and the re-used variate in y (stage 1).
    pub j: u32,
    ry: f32,
    /// After stage 1, the guide entry's index; after stage 2, the CDF range.
    lo: u32,
    hi: u32,
    /// The cell of the strip and the re-used variate in x (stage 3).
    pub i: u32,
    rx: f32,
}

impl CellWalk {
    /// The re-used variates `(x, y)` that place the point in the cell (after stage 3).
    #[inline(always)]
    pub fn variates(&self) -> [f32; 2] {
        [self.rx, self.ry]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdf_reuse_picks_intervals_and_rescales() {
        let cdf = [0.25, 0.25, 1.0];
        assert_eq!(sample_cdf_reuse(&cdf, 0.0), (0, 0.0));
        let (i, r) = sample_cdf_reuse(&cdf, 0.125);
        assert_eq!(i, 0);
        assert!((r - 0.5).abs() < 1e-6);
        // The empty middle interval is never chosen.
        let (i, r) = sample_cdf_reuse(&cdf, 0.25);
        assert_eq!(i, 2);
        assert!(r.abs() < 1e-6);
        assert_eq!(sample_cdf_reuse(&cdf, 0.999_999).0, 2);
    }

    /// The guided search returns [`sample_cdf_reuse`]'s index for every variate, on CDFs
    /// with empty intervals, one dominant interval and uniform steps (so that the guide's
    /// buckets hold from zero to many entries), at bucket edges and in between.
    #[test]
    fn guided_search_equals_the_plain_search() {
        let masses: Vec<Vec<f64>> = vec![
            vec![1.0; 37],
            (0..100)
                .map(|i| if i % 3 == 0 { 0.0 } else { i as f64 })
                .collect(),
            (0..64).map(|i| if i == 40 { 1e6 } else { 1e-3 }).collect(),
            vec![0.0, 0.0, 5.0, 0.0],
            vec![2.0],
        ];
        for m in masses {
            for buckets in [1, 3, m.len().div_ceil(4), m.len() * 2] {
                let (cdf, guide) = cdf_and_guide(&m, buckets);
                let n = 4000;
                // Bucket edges and their neighbouring floats, where `⌊u · G⌋` rounds.
                let edges = (0..=buckets).flat_map(|k| {
                    let e = k as f32 / buckets as f32;
                    [
                        e,
                        f32::from_bits(e.to_bits().saturating_sub(1)),
                        f32::from_bits(e.to_bits().saturating_sub(2)),
                        f32::from_bits(e.to_bits() + 1),
                    ]
                });
                let grid = (0..n).map(|a| a as f32 / n as f32);
                let near = cdf
                    .iter()
                    .flat_map(|&c| [c, f32::from_bits(c.to_bits().saturating_sub(1)), c + 1e-7]);
                for u in edges
                    .chain(grid)
                    .chain(near)
                    .filter(|&u| (0.0..1.0).contains(&u))
                {
                    let (i, r) = sample_cdf_reuse_guided(&cdf, &guide, u);
                    let (j, q) = sample_cdf_reuse(&cdf, u);
                    assert_eq!(
                        (i, r.to_bits()),
                        (j, q.to_bits()),
                        "reuse: u = {u}, {} entries, {buckets} buckets",
                        m.len()
                    );
                    assert_eq!(
                        guided_search(&cdf, &guide, u),
                        sample_cdf_reuse(&cdf, u).0,
                        "u = {u}, {} entries, {buckets} buckets",
                        m.len()
                    );
                }
            }
        }
    }

    /// The density integrates to one, and the sampler's CDF matches the integral of the
    /// density (checked by the mass below v = ½ and left of u = ½ over a grid of samples).
    #[test]
    fn bilinear_density_is_normalised_and_sampled() {
        let f = vec![0.0, 1.0, 4.0, 2.0, 0.5, 3.0, 1.0, 0.0, 2.0];
        let d = Bilinear2D::new(3, 3, f);
        let n = 400;
        let mut integral = 0.0f64;
        for a in 0..n {
            for b in 0..n {
                let p = [(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32];
                integral += d.eval(p) as f64;
            }
        }
        integral /= (n * n) as f64;
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
        let mut inside = 0usize;
        for a in 0..n {
            for b in 0..n {
                let u = [(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32];
                let (p, pdf) = d.sample(u).unwrap();
                assert!((pdf - d.eval(p)).abs() <= 1e-6 * pdf.max(1.0));
                if p[0] < 0.5 && p[1] < 0.5 {
                    inside += 1;
                }
            }
        }
        // Mass of the lower-left quarter by quadrature.
        let mut q = 0.0f64;
        for a in 0..n / 2 {
            for b in 0..n / 2 {
                q += d.eval([(a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32]) as f64;
            }
        }
        q /= (n * n) as f64;
        let frac = inside as f64 / (n * n) as f64;
        assert!((frac - q).abs() < 5e-3, "sampled {frac} vs integrated {q}");
    }
}
