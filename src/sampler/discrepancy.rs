//! Discrepancy of point sets in `[0,1)^d`.
//!
//! * **L2-star discrepancy** by Warnock's formula (Warnock 1972, "Computational
//!   investigations of low-discrepancy point sets"):
//!   `T² = 3^{-d} − (2^{1−d}/N) Σ_i Π_k (1 − x_{ik}²) + (1/N²) Σ_{i,j} Π_k (1 − max(x_{ik}, x_{jk}))`,
//!   `O(N² d)`.
//! * **Star discrepancy** `D* = sup_y |vol[0,y) − A([0,y))/N|`: exact on the critical grid
//!   spanned by the point coordinates and 1 (Niederreiter 1972; the sup is attained there
//!   for open or closed boxes), `O((N+1)^d · N d)`, used when that is small; otherwise
//!   lower and upper bounds from a regular `k^d` grid of prefix counts: for `y` in cell `g`,
//!   `vol(y) − A[0,y)/N ≤ vol((g+1)/k) − A[0,g/k)/N` and
//!   `A[0,y]/N − vol(y) ≤ A[0,(g+1)/k)/N − vol(g/k)`, while the grid nodes themselves give
//!   a lower bound.

/// Warnock's L2-star discrepancy of `n = pts.len() / d` points stored row by row.
pub fn l2_star(pts: &[f64], d: usize) -> f64 {
    let n = pts.len() / d;
    let rows: Vec<&[f64]> = pts.chunks_exact(d).collect();
    let t1 = 3f64.powi(-(d as i32));
    let t2: f64 = rows
        .iter()
        .map(|x| x.iter().map(|&v| 1.0 - v * v).product::<f64>())
        .sum::<f64>()
        * 2f64.powi(1 - d as i32)
        / n as f64;
    let mut t3 = 0.0;
    for (i, a) in rows.iter().enumerate() {
        t3 += a.iter().map(|&v| 1.0 - v).product::<f64>();
        for b in &rows[i + 1..] {
            t3 += 2.0
                * a.iter()
                    .zip(*b)
                    .map(|(&u, &v)| 1.0 - u.max(v))
                    .product::<f64>();
        }
    }
    t3 /= (n * n) as f64;
    (t1 - t2 + t3).max(0.0).sqrt()
}

/// Bounds on the star discrepancy and how they were obtained.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StarBounds {
    pub lower: f64,
    pub upper: f64,
    /// `"exact-critical-grid"` or `"regular-grid k=K"`.
    pub method: String,
}

/// Work limit (point-box tests) for the exact critical-grid computation.
pub const EXACT_WORK_LIMIT: f64 = 2e8;
/// Largest number of nodes of the regular grid.
pub const GRID_NODES_LIMIT: usize = 1 << 22;

/// The star discrepancy: exact when cheap, else regular-grid bounds.
pub fn star(pts: &[f64], d: usize) -> StarBounds {
    let n = pts.len() / d;
    let work = (n as f64 + 1.0).powi(d as i32) * n as f64 * d as f64;
    if work <= EXACT_WORK_LIMIT {
        let v = star_exact(pts, d);
        StarBounds {
            lower: v,
            upper: v,
            method: "exact-critical-grid".into(),
        }
    } else {
        let mut k = 1usize;
        while (k + 2).pow(d as u32) <= GRID_NODES_LIMIT {
            k += 1;
        }
        let (lower, upper) = star_grid_bounds(pts, d, k);
        StarBounds {
            lower,
            upper,
            method: format!("regular-grid k={k}"),
        }
    }
}

/// Exact star discrepancy over the critical grid (open and closed boxes).
pub fn star_exact(pts: &[f64], d: usize) -> f64 {
    let rows: Vec<&[f64]> = pts.chunks_exact(d).collect();
    let n = rows.len();
    let mut axes: Vec<Vec<f64>> = (0..d)
        .map(|k| {
            let mut a: Vec<f64> = rows.iter().map(|r| r[k]).collect();
            a.push(1.0);
            a.sort_by(f64::total_cmp);
            a.dedup();
            a
        })
        .collect();
    axes.iter_mut().for_each(|a| a.shrink_to_fit());
    let mut idx = vec![0usize; d];
    let mut best = 0.0f64;
    let mut y = vec![0.0; d];
    loop {
        for k in 0..d {
            y[k] = axes[k][idx[k]];
        }
        let vol: f64 = y.iter().product();
        let (mut open, mut closed) = (0usize, 0usize);
        for r in &rows {
            if r.iter().zip(&y).all(|(a, b)| a < b) {
                open += 1;
            }
            if r.iter().zip(&y).all(|(a, b)| a <= b) {
                closed += 1;
            }
        }
        best = best
            .max(vol - open as f64 / n as f64)
            .max(closed as f64 / n as f64 - vol);
        // next grid node
        let mut k = 0;
        loop {
            if k == d {
                return best;
            }
            idx[k] += 1;
            if idx[k] < axes[k].len() {
                break;
            }
            idx[k] = 0;
            k += 1;
        }
    }
}

/// Lower and upper bounds on the star discrepancy from a `k^d` grid (see module docs).
pub fn star_grid_bounds(pts: &[f64], d: usize, k: usize) -> (f64, f64) {
    let n = pts.len() / d;
    let side = k + 1;
    let total = side.pow(d as u32);
    // counts[g] after prefix sums = number of points in [0, g/k) (node coordinates 0..=k)
    let mut counts = vec![0u32; total];
    for r in pts.chunks_exact(d) {
        let mut lin = 0;
        for &v in r.iter().rev() {
            let c = ((v * k as f64) as usize).min(k - 1);
            lin = lin * side + c + 1; // point in cell c counts for nodes > c
        }
        counts[lin] += 1;
    }
    let mut stride = 1;
    for _ in 0..d {
        for i in 0..total {
            if (i / stride) % side != 0 {
                counts[i] += counts[i - stride];
            }
        }
        stride *= side;
    }
    let coords = |mut lin: usize| -> Vec<usize> {
        (0..d)
            .map(|_| {
                let c = lin % side;
                lin /= side;
                c
            })
            .collect()
    };
    let vol = |g: &[usize]| g.iter().map(|&c| c as f64 / k as f64).product::<f64>();
    let (mut lower, mut upper) = (0.0f64, 0.0f64);
    for lin in 0..total {
        let g = coords(lin);
        let a = counts[lin] as f64 / n as f64;
        lower = lower.max((vol(&g) - a).abs());
        if g.iter().all(|&c| c < k) {
            let g1: Vec<usize> = g.iter().map(|c| c + 1).collect();
            let lin1: usize = g1.iter().rev().fold(0, |acc, &c| acc * side + c);
            let a1 = counts[lin1] as f64 / n as f64;
            upper = upper.max(vol(&g1) - a).max(a1 - vol(&g));
        }
    }
    (lower, upper.max(lower))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Warnock's formula against closed forms: one point at the origin in 1D has
    /// T² = 1/3 − 1 + 1 = 1/3; the centred point 1/2 has T² = 1/3 − 3/4 + 1/2 = 1/12.
    #[test]
    fn l2_star_closed_forms() {
        assert!((l2_star(&[0.0], 1) - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((l2_star(&[0.5], 1) - (1.0f64 / 12.0).sqrt()).abs() < 1e-12);
    }

    /// Star discrepancy: the 1D centred grid (i + 1/2)/N has D* = 1/(2N) exactly; the grid
    /// bounds bracket the exact value in 2D.
    #[test]
    fn star_values_and_bounds() {
        let n = 16;
        let pts: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64).collect();
        assert!((star_exact(&pts, 1) - 0.5 / n as f64).abs() < 1e-12);
        let pts2: Vec<f64> = (0..64u32)
            .flat_map(|i| {
                [
                    i as f64 / 64.0,
                    (i.reverse_bits() >> 26) as f64 / 64.0 + 0.007,
                ]
            })
            .collect();
        let exact = star_exact(&pts2, 2);
        for k in [4, 16, 50] {
            let (lo, hi) = star_grid_bounds(&pts2, 2, k);
            assert!(
                lo <= exact + 1e-12 && exact <= hi + 1e-12,
                "k {k}: {lo} {exact} {hi}"
            );
        }
    }
}
