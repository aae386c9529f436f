//! The t-value of a two-dimensional projection, the quality Joe & Kuo (2008) optimise.
//!
//! The first `2^m` points of dimensions `(i, j)` form a `(t, m, 2)`-net (Niederreiter 1987)
//! iff for every split `a + b = m − t` the `m − t` rows made of the first `a` rows of `C_i`
//! and the first `b` rows of `C_j` (generator matrices truncated to `m` columns; row `r` =
//! digit `r + 1`, column `k` = index bit `k`, i.e. bit `31 − r` of `v_k`) are linearly
//! independent over GF(2). The t-value is the smallest such `t`.

use super::directions::directions;

/// Row `r` of the `m`-column generator matrix of dimension `dim`, as a bit mask.
fn gen_row(dim: usize, r: u32, m: u32) -> u32 {
    let v = directions().get(dim);
    (0..m).fold(0, |acc, k| acc | (((v[k as usize] >> (31 - r)) & 1) << k))
}

fn full_rank(rows: impl Iterator<Item = u32>) -> bool {
    let mut basis = [0u32; 32]; // by highest set bit
    for mut r in rows {
        loop {
            if r == 0 {
                return false;
            }
            let h = 31 - r.leading_zeros() as usize;
            if basis[h] == 0 {
                basis[h] = r;
                break;
            }
            r ^= basis[h];
        }
    }
    true
}

/// The t-value of the first `2^m` points of (0-based) dimensions `i` and `j`, `1 ≤ m ≤ 32`.
pub fn t_value(i: usize, j: usize, m: u32) -> crate::Result<u32> {
    let n = directions().len();
    if i >= n || j >= n {
        return Err(crate::Error::Invalid(format!(
            "dimensions must be within 1..={n} (1-based)"
        )));
    }
    if !(1..=32).contains(&m) {
        return Err(crate::Error::Invalid(format!(
            "m = {m} must be within 1..=32"
        )));
    }
    for k in (0..=m).rev() {
        let ok = (0..=k).all(|a| {
            let b = k - a;
            full_rank(
                (0..a)
                    .map(|r| gen_row(i, r, m))
                    .chain((0..b).map(|r| gen_row(j, r, m))),
            )
        });
        if ok {
            return Ok(m - k);
        }
    }
    unreachable!("k = 0 is always full rank")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::sobol::sobol_u32;

    /// Sobol dimensions 1 and 2 form a (0,2)-sequence: t = 0 for every m.
    #[test]
    fn first_two_dims_are_0_2_sequence() {
        for m in 1..=32 {
            assert_eq!(t_value(0, 1, m).unwrap(), 0);
        }
        // A dimension paired with itself is no 2D net at all.
        assert!(t_value(3, 3, 8).unwrap() > 0);
    }

    /// The analytic t-value agrees with elementary-interval counting on the points.
    #[test]
    fn t_value_matches_counting() {
        for &(i, j) in &[(1usize, 2usize), (2, 5), (10, 200), (1111, 1112), (4, 4)] {
            let m = 10;
            let t = t_value(i, j, m).unwrap();
            let is_net = |t: u32| {
                (0..=m - t).all(|a| {
                    let b = m - t - a;
                    let mut c = vec![0u32; 1 << (m - t)];
                    for p in 0..(1u32 << m) {
                        let x = (sobol_u32(p, i) as u64 >> (32 - a)) as usize;
                        let y = (sobol_u32(p, j) as u64 >> (32 - b)) as usize;
                        c[(x << b) | y] += 1;
                    }
                    c.iter().all(|&k| k == 1 << t)
                })
            };
            assert!(is_net(t), "({i},{j}) not a ({t},{m},2)-net");
            if t > 0 {
                assert!(!is_net(t - 1), "({i},{j}) is a ({},{m},2)-net", t - 1);
            }
        }
    }
}
