//! Sobol's properties A and A′ (Sobol 1976, "Uniformly distributed sequences with an
//! additional uniform property"; see also Joe & Kuo 2008 §2).
//!
//! **Property A** for dimensions `J = {j_1 … j_d}`: the first `2^d` points put exactly one
//! point in each of the `2^d` cubes of side 1/2. The first binary digit of coordinate `j`
//! of point `i < 2^d` is `⨁_k i_k · top(v_{j,k})`, `k = 0 … d-1` (index bits), where
//! `top(v)` is bit 31 of direction number `v` — equivalently bit `k` of `m_{j,k+1}`. So the
//! map from the `d` index bits to the `d` first digits is the `d × d` GF(2) matrix
//! `M[j][k] = top(v_{j,k})`, and property A ⇔ `M` is nonsingular. (The van der Corput
//! dimension contributes the unit row `e_0`.)
//!
//! **Property A′**: the first `4^d` points put one point in each of the `4^d` cubes of side
//! 1/4 ⇔ the `2d × 2d` matrix of the top *two* bits of `v_{j,k}`, `k = 0 … 2d-1`, is
//! nonsingular.
//!
//! Prefix check for all `d ≤ D` in one pass: add the rows of dimension `d` (full width `D`
//! or `2D`) to an echelon basis whose pivots are each vector's *lowest* set column; then the
//! rank of the leading `d × d` block is the number of pivots below `d` (vectors with
//! distinct lowest columns `< d` stay independent when truncated, those with lowest column
//! `≥ d` truncate to zero). `O(D² · D/64)` word operations instead of `O(D⁴/64)`.
//!
//! The empirical check generates the points (Gray code) and counts per elementary cube;
//! it is feasible while the cube count is small, and every result names its method.

use super::directions::{Directions, directions};
use super::gray::GraySobol;

/// Which property.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Property {
    A,
    APrime,
}

impl Property {
    /// Leading bits per coordinate the property looks at.
    pub fn bits(self) -> usize {
        match self {
            Property::A => 1,
            Property::APrime => 2,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Property::A => "a",
            Property::APrime => "a-prime",
        }
    }
}

impl std::str::FromStr for Property {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "a" | "A" => Ok(Property::A),
            "a-prime" | "a'" | "A'" => Ok(Property::APrime),
            _ => Err(crate::Error::Invalid(format!(
                "unknown property `{s}`; expected `a` or `a-prime`"
            ))),
        }
    }
}

/// A GF(2) row of `words` 64-bit words.
type Row = Vec<u64>;

fn row_of(table: &Directions, dim: usize, bit: usize, width: usize) -> Row {
    let mut r = vec![0u64; width.div_ceil(64)];
    let v = table.extended(dim, width);
    for (k, &x) in v.iter().enumerate() {
        if (x >> (31 - bit)) & 1 == 1 {
            r[k / 64] |= 1 << (k % 64);
        }
    }
    r
}

/// Echelon basis keyed by each vector's lowest set column.
struct LowBasis {
    by_pivot: Vec<Option<Row>>,
}

impl LowBasis {
    fn new(width: usize) -> Self {
        LowBasis {
            by_pivot: vec![None; width],
        }
    }
    /// Inserts `r`; returns its pivot, or `None` if it is dependent.
    fn insert(&mut self, mut r: Row) -> Option<usize> {
        loop {
            let (w, word) = r.iter().enumerate().find(|(_, x)| **x != 0)?;
            let p = w * 64 + word.trailing_zeros() as usize;
            match &self.by_pivot[p] {
                Some(b) => r.iter_mut().zip(b).for_each(|(x, y)| *x ^= y),
                None => {
                    self.by_pivot[p] = Some(r);
                    return Some(p);
                }
            }
        }
    }
}

/// GF(2) rank of a set of rows (plain Gaussian elimination).
fn rank(rows: Vec<Row>, width: usize) -> usize {
    let mut b = LowBasis::new(width);
    rows.into_iter()
        .filter(|r| b.insert(r.clone()).is_some())
        .count()
}

/// Analytic check of `prop` for every prefix `1..=max_d` of the table's dimensions:
/// element `d-1` says whether the first `d` dimensions have the property.
pub fn analytic_prefixes(prop: Property, max_d: usize) -> crate::Result<Vec<bool>> {
    let table = directions();
    if max_d > table.len() {
        return Err(crate::Error::Invalid(format!(
            "prefix {max_d} is beyond the table's {} dimensions",
            table.len()
        )));
    }
    let nb = prop.bits();
    let width = nb * max_d;
    let mut basis = LowBasis::new(width);
    let mut pivots_at = vec![false; width];
    let mut below = 0usize; // pivots below the current bound
    let mut bound = 0usize;
    let mut out = Vec::with_capacity(max_d);
    for d in 0..max_d {
        // The new column bound is nb·(d+1): the first 2^(nb·(d+1)) points use that many
        // index bits (beyond 32 via the extended direction numbers).
        let new_bound = nb * (d + 1);
        while bound < new_bound {
            if pivots_at[bound] {
                below += 1;
            }
            bound += 1;
        }
        for bit in 0..nb {
            if let Some(p) = basis.insert(row_of(table, d, bit, width)) {
                pivots_at[p] = true;
                if p < bound {
                    below += 1;
                }
            }
        }
        out.push(below == new_bound);
    }
    Ok(out)
}

/// Analytic check for an explicit set of (0-based) dimensions: the `2^d` (A) or `4^d` (A′)
/// first points of those dimensions.
pub fn analytic_set(prop: Property, dims: &[usize]) -> crate::Result<bool> {
    let table = directions();
    check_dims(table, dims)?;
    let nb = prop.bits();
    let width = nb * dims.len();
    let rows = dims
        .iter()
        .flat_map(|&d| (0..nb).map(move |b| (d, b)))
        .map(|(d, b)| row_of(table, d, b, width))
        .collect();
    Ok(rank(rows, width) == width)
}

fn check_dims(table: &Directions, dims: &[usize]) -> crate::Result<()> {
    if dims.is_empty() {
        return Err(crate::Error::Invalid("empty dimension set".into()));
    }
    match dims.iter().find(|&&d| d >= table.len()) {
        Some(d) => Err(crate::Error::Invalid(format!(
            "dimension {} is beyond the table's {}",
            d + 1,
            table.len()
        ))),
        None => Ok(()),
    }
}

/// Largest number of elementary cubes (= points) the empirical check will count.
pub const EMPIRICAL_MAX_CELLS: u64 = 1 << 20;

/// Whether the empirical check of `prop` on `d` dimensions is within
/// [`EMPIRICAL_MAX_CELLS`].
pub fn empirical_feasible(prop: Property, d: usize) -> bool {
    prop.bits() * d <= EMPIRICAL_MAX_CELLS.trailing_zeros() as usize
}

/// Empirical check: generate the first `2^(nb·d)` points of `dims` and count the points in
/// each cube of side `2^-nb`; `None` where that is infeasible.
pub fn empirical_set(prop: Property, dims: &[usize]) -> crate::Result<Option<bool>> {
    check_dims(directions(), dims)?;
    if !empirical_feasible(prop, dims.len()) {
        return Ok(None);
    }
    let nb = prop.bits() as u32;
    let cells_log2 = nb * dims.len() as u32;
    let n = 1u64 << cells_log2;
    let mut counts = vec![0u32; n as usize];
    let mut g = GraySobol::new(dims, n)?;
    while let Some((_, p)) = g.next() {
        let mut cell = 0usize;
        for &x in p {
            cell = (cell << nb) | (x >> (32 - nb)) as usize;
        }
        counts[cell] += 1;
    }
    Ok(Some(counts.iter().all(|&c| c == 1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Property A holds for every prefix of the first 256 dimensions (Joe & Kuo 2008 chose
    /// their table for property A up to dimension 1111).
    #[test]
    fn property_a_first_256_prefixes() {
        let p = analytic_prefixes(Property::A, 256).unwrap();
        assert!(p.iter().all(|&h| h));
    }

    /// Published fact: the first prefix without property A is d = 1112 (Joe & Kuo 2008:
    /// property A up to dimension 1111).
    #[test]
    fn property_a_first_fails_after_1111() {
        let p = analytic_prefixes(Property::A, 1200).unwrap();
        let first = p.iter().position(|&h| !h).map(|i| i + 1);
        assert_eq!(first, Some(1112));
    }

    /// The incremental prefix rank equals a from-scratch rank of each leading block.
    #[test]
    fn incremental_matches_direct() {
        for prop in [Property::A, Property::APrime] {
            let max = if prop == Property::A { 80 } else { 20 };
            let inc = analytic_prefixes(prop, max).unwrap();
            for d in 1..=max {
                let dims: Vec<usize> = (0..d).collect();
                assert_eq!(
                    inc[d - 1],
                    analytic_set(prop, &dims).unwrap(),
                    "{prop:?} d {d}"
                );
            }
        }
    }

    /// Analytic and empirical checks agree wherever both run: every prefix within reach,
    /// and sets chosen to include failures.
    #[test]
    fn empirical_agrees_with_analytic() {
        for prop in [Property::A, Property::APrime] {
            let max = if prop == Property::A { 14 } else { 7 };
            let inc = analytic_prefixes(prop, max).unwrap();
            for d in 1..=max {
                let dims: Vec<usize> = (0..d).collect();
                assert_eq!(
                    Some(inc[d - 1]),
                    empirical_set(prop, &dims).unwrap(),
                    "{prop:?} d {d}"
                );
            }
        }
        let mut found_false = false;
        for start in (0..2000).step_by(97) {
            let dims: Vec<usize> = (0..4).map(|k| start + 331 * k).collect();
            for prop in [Property::A, Property::APrime] {
                let a = analytic_set(prop, &dims).unwrap();
                found_false |= !a;
                assert_eq!(
                    Some(a),
                    empirical_set(prop, &dims).unwrap(),
                    "{prop:?} {dims:?}"
                );
            }
        }
        assert!(found_false, "the sample of sets should include failures");
        // A repeated dimension can never have property A.
        assert!(!analytic_set(Property::A, &[3, 3]).unwrap());
        assert_eq!(empirical_set(Property::A, &[3, 3]).unwrap(), Some(false));
    }
}
