//! The Joe–Kuo D(6) direction numbers (Joe & Kuo 2008, "Constructing Sobol sequences with
//! better two-dimensional projections", SIAM J. Sci. Comput. 30), 21 201 dimensions.
//!
//! The table text is embedded with `include_str!` — a library that must run anywhere cannot
//! look for `data/` at run time — and parsed once, lazily, into 32 direction numbers per
//! dimension (`std::sync::OnceLock`: immutable after initialisation, no global mutable
//! state). Parsing the 21 200 lines takes a few milliseconds in a release build; a build
//! script generating a binary table would save that once per process but add a 2.7 MB
//! generated source, which was not worth it.
//!
//! Conventions (those of Joe & Kuo's own generator and of SciPy): dimension index 0 is the
//! van der Corput sequence (`v_k = 2^(31-k)`, not in the file); index `j ≥ 1` is line `j` of
//! the file, i.e. Joe–Kuo's dimension `j + 1`. Direction number `v_k` (k = 0-based bit of
//! the sample index) is `m_{k+1} · 2^(31-k)` for the initial `m`, and for `k ≥ s` the
//! recurrence of Bratley & Fox (1988, Algorithm 659):
//! `v_k = v_{k-s} ⊕ (v_{k-s} >> s) ⊕ ⨁_{i=1}^{s-1} a_i v_{k-i}`.

use std::sync::OnceLock;

/// Bits per coordinate and hence the largest number of index bits: 2^32 points.
pub const BITS: usize = 32;
/// Dimensions in the embedded table, including the van der Corput dimension.
pub const NUM_DIMENSIONS: usize = 21201;

const TABLE_TEXT: &str = include_str!("../../../data/sobol/new-joe-kuo-6.21201");

/// Dimensions that also get nibble tables for fast direct evaluation (see
/// [`Directions::eval`]): 512 bytes each, 512 KiB in all, built with the table.
pub const FAST_DIMENSIONS: usize = 1024;

/// Direction numbers of every dimension, plus the primitive polynomial data they came from.
#[derive(Debug)]
pub struct Directions {
    v: Vec<[u32; BITS]>,
    /// `nibbles[d][j][n]` = XOR of the direction numbers `v_{4j+b}` for the set bits `b`
    /// of nibble `n`, for the first [`FAST_DIMENSIONS`] dimensions.
    nibbles: Vec<[[u32; 16]; 8]>,
    /// Degree `s` of each dimension's primitive polynomial (0 for van der Corput).
    degree: Vec<u8>,
    /// Its inner coefficients `a` (Joe–Kuo's encoding).
    coeffs: Vec<u32>,
}

impl Directions {
    /// Number of dimensions.
    #[inline]
    pub fn len(&self) -> usize {
        self.v.len()
    }
    /// Never true for the embedded table.
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }
    /// The 32 direction numbers of (0-based) dimension `dim`; panics if out of range
    /// (callers validate dimensions first).
    #[inline]
    pub fn get(&self, dim: usize) -> &[u32; BITS] {
        &self.v[dim]
    }
    /// Point `index` of dimension `dim` (unscrambled). A randomly shuffled index has ~16 set
    /// bits, and the bit loop's unpredictable trip count made it the sampler's hot spot;
    /// eight nibble-table lookups are branch-free and take about a third of the time. Both
    /// paths give identical bits (tested).
    #[inline(always)]
    pub fn eval(&self, dim: usize, index: u32) -> u32 {
        match self.nibbles.get(dim) {
            Some(t) => {
                let mut x = 0;
                for (j, tj) in t.iter().enumerate() {
                    x ^= tj[((index >> (4 * j)) & 15) as usize];
                }
                x
            }
            None => super::sobol_with(&self.v[dim], index),
        }
    }

    /// Degree of the primitive polynomial of dimension `dim`.
    pub fn degree(&self, dim: usize) -> u32 {
        self.degree[dim] as u32
    }

    /// The leading 32 bits of the first `count` direction numbers of `dim`, `count` possibly
    /// beyond 32 — needed by property A/A′ checks of many dimensions, whose `2^d` points
    /// use `d` index bits. Direction number `v_k` is the fraction `m_{k+1} / 2^{k+1}`; the
    /// recurrence only XORs and shifts *right*, so its leading 32 bits follow from the
    /// leading 32 bits of the earlier ones (low bits never carry upwards). For `k ≥ 32`
    /// the value is not representable in a 32-bit sequence, but its leading bits are exact.
    pub fn extended(&self, dim: usize, count: usize) -> Vec<u32> {
        let mut v: Vec<u32> = self.v[dim].iter().copied().take(count).collect();
        let s = self.degree[dim] as usize;
        let a = self.coeffs[dim];
        for k in BITS..count {
            let x = if s == 0 {
                0 // van der Corput: v_k = 2^-(k+1) has no leading 32 bits
            } else {
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for i in 1..s {
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        x ^= v[k - i];
                    }
                }
                x
            };
            v.push(x);
        }
        v
    }

    /// Parses a table in Joe & Kuo's text format (header line, then `d s a m_1 … m_s`).
    /// Errors name the line and what was wrong; `name` is used in messages only.
    pub fn parse(text: &str, name: &str) -> crate::Result<Directions> {
        let mut v = Vec::with_capacity(NUM_DIMENSIONS);
        let mut degree = Vec::with_capacity(NUM_DIMENSIONS);
        let mut vdc = [0u32; BITS];
        for (k, x) in vdc.iter_mut().enumerate() {
            *x = 1 << (31 - k);
        }
        v.push(vdc);
        degree.push(0);
        let mut coeffs = vec![0];
        for (lineno, line) in text.lines().enumerate() {
            let lineno = lineno + 1;
            let line = line.trim();
            if lineno == 1 && line.starts_with('d') || line.is_empty() {
                continue;
            }
            let bad = |msg: String| crate::Error::parse(name, lineno, msg);
            let mut it = line.split_ascii_whitespace().map(|t| {
                t.parse::<u32>()
                    .map_err(|_| bad(format!("expected an unsigned integer, found `{t}`")))
            });
            let mut next = |what: &str| {
                it.next()
                    .unwrap_or_else(|| Err(bad(format!("missing {what}"))))
            };
            let d = next("dimension")?;
            let s = next("degree s")? as usize;
            let a = next("coefficients a")?;
            if d as usize != v.len() + 1 {
                return Err(bad(format!(
                    "expected dimension {}, found {d}",
                    v.len() + 1
                )));
            }
            if s == 0 || s > BITS {
                return Err(bad(format!("degree s = {s} is outside 1..=32")));
            }
            let mut dir = [0u32; BITS];
            for (k, slot) in dir.iter_mut().enumerate().take(s) {
                let m = next("direction integer m")?;
                // m_{k+1} must be odd and below 2^(k+1) so that v_k has its leading one at
                // bit 31-k (the upper-triangular generator matrix of a Sobol sequence).
                if m & 1 == 0 || (m >> (k + 1)) != 0 {
                    return Err(bad(format!(
                        "m_{} = {m} must be odd and less than 2^{}",
                        k + 1,
                        k + 1
                    )));
                }
                *slot = m << (31 - k);
            }
            if it.next().is_some() {
                return Err(bad(format!("more than s = {s} direction integers")));
            }
            for k in s..BITS {
                let mut x = dir[k - s] ^ (dir[k - s] >> s);
                for i in 1..s {
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        x ^= dir[k - i];
                    }
                }
                dir[k] = x;
            }
            v.push(dir);
            degree.push(s as u8);
            coeffs.push(a);
        }
        let nibbles = v
            .iter()
            .take(FAST_DIMENSIONS)
            .map(|dir| {
                let mut t = [[0u32; 16]; 8];
                for (j, tj) in t.iter_mut().enumerate() {
                    for (n, slot) in tj.iter_mut().enumerate() {
                        *slot = (0..4)
                            .filter(|b| (n >> b) & 1 == 1)
                            .fold(0, |acc, b| acc ^ dir[4 * j + b]);
                    }
                }
                t
            })
            .collect();
        Ok(Directions {
            v,
            nibbles,
            degree,
            coeffs,
        })
    }
}

/// The embedded Joe–Kuo table, parsed on first use.
pub fn directions() -> &'static Directions {
    static TABLE: OnceLock<Directions> = OnceLock::new();
    TABLE.get_or_init(|| {
        // The text is part of the binary and covered by tests, so failure here is a build
        // defect, not bad input.
        Directions::parse(TABLE_TEXT, "data/sobol/new-joe-kuo-6.21201")
            .expect("embedded Joe–Kuo table must parse")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The embedded table parses completely: 21 201 dimensions, degrees as published
    /// (dimension 2 has s = 1, the last has s = 18).
    #[test]
    fn embedded_table_parses() {
        let t = directions();
        assert_eq!(t.len(), NUM_DIMENSIONS);
        assert_eq!(t.degree(1), 1);
        assert_eq!(t.degree(NUM_DIMENSIONS - 1), 18);
        // v_k = m_{k+1} / 2^{k+1} with m odd: its lowest one is at bit 31-k (the generator
        // matrix is upper triangular with unit diagonal).
        for d in [0, 1, 2, 100, 1110, 21200] {
            for (k, &x) in t.get(d).iter().enumerate() {
                assert_eq!(x.trailing_zeros() as usize, 31 - k, "dim {d} k {k}");
            }
        }
        // The nibble tables give the same points as the bit loop.
        for d in [0, 1, 5, 1023] {
            for i in (0..5000u32).chain([u32::MAX, 0x8000_0001, 0xdead_beef]) {
                assert_eq!(t.eval(d, i), crate::sampler::sobol::sobol_with(t.get(d), i));
            }
        }
        // The extended numbers continue the same recurrence.
        for d in [1, 2, 50, 21200] {
            let e = t.extended(d, 100);
            assert_eq!(&e[..32], t.get(d));
            assert!(e[32..].iter().any(|&x| x != 0));
        }
    }

    /// Malformed text is an error naming the line, never a panic.
    #[test]
    fn malformed_lines_are_errors() {
        let e = Directions::parse("d s a m\n2 1 0 2\n", "x").unwrap_err();
        assert!(e.to_string().starts_with("x:2:"), "{e}");
        let e = Directions::parse("d s a m\n2 2 0 1\n", "x").unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        let e = Directions::parse("d s a m\n3 1 0 1\n", "x").unwrap_err();
        assert!(e.to_string().contains("expected dimension 2"), "{e}");
    }
}
