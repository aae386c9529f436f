//! Gray-code sequential evaluation (Antonov & Saleev 1979; Bratley & Fox 1988): consecutive
//! Gray codes `g(n) = n ⊕ (n >> 1)` differ in one bit, bit `ctz(n)`, so point `g(n)` is
//! point `g(n-1)` XOR one direction number — one XOR per dimension per point instead of
//! one per set index bit. The order differs from the natural order, but the first `2^m`
//! points are the same *set*, which is all the point-set tools (elementary-cube counting,
//! discrepancy) need.

use super::directions::{Directions, directions};

/// Iterates the unscrambled Sobol points of a list of (0-based) dimensions in Gray-code
/// order; item `n` is `(g(n), point of index g(n))`, coordinates as 32-bit integers.
pub struct GraySobol<'a> {
    table: &'a Directions,
    dims: Vec<usize>,
    state: Vec<u32>,
    n: u64,
    end: u64,
}

impl GraySobol<'static> {
    /// The first `count` points (`count ≤ 2^32`) of dimensions `dims`, which must all be
    /// below [`super::directions::NUM_DIMENSIONS`] (checked: an error otherwise).
    pub fn new(dims: &[usize], count: u64) -> crate::Result<Self> {
        let table = directions();
        if let Some(&d) = dims.iter().find(|&&d| d >= table.len()) {
            return Err(crate::Error::Invalid(format!(
                "Sobol dimension {} (1-based) is beyond the table's {}",
                d + 1,
                table.len()
            )));
        }
        if count > 1 << 32 {
            return Err(crate::Error::Invalid(format!(
                "a 32-bit Sobol sequence has 2^32 points, {count} requested"
            )));
        }
        Ok(GraySobol {
            table,
            dims: dims.to_vec(),
            state: vec![0; dims.len()],
            n: 0,
            end: count,
        })
    }
}

impl GraySobol<'_> {
    /// Advances and returns the next point, or `None` after `count` points. Borrowing the
    /// internal buffer avoids an allocation per point.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Option<(u32, &[u32])> {
        if self.n >= self.end {
            return None;
        }
        if self.n > 0 {
            let bit = (self.n as u32).trailing_zeros() as usize;
            for (s, &d) in self.state.iter_mut().zip(&self.dims) {
                *s ^= self.table.get(d)[bit];
            }
        }
        let g = (self.n ^ (self.n >> 1)) as u32;
        self.n += 1;
        Some((g, &self.state))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::sobol::sobol_u32;

    /// Gray-code evaluation gives exactly the direct-index point of the Gray-code index.
    #[test]
    fn gray_matches_direct() {
        let dims = [0usize, 1, 2, 7, 1110, 21200];
        let mut g = GraySobol::new(&dims, 5000).unwrap();
        let mut count = 0;
        while let Some((idx, p)) = g.next() {
            for (k, &d) in dims.iter().enumerate() {
                assert_eq!(p[k], sobol_u32(idx, d));
            }
            count += 1;
        }
        assert_eq!(count, 5000);
        assert!(GraySobol::new(&[21201], 1).is_err());
    }
}
