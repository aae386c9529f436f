//! Randomisations of a digital sequence's 32-bit coordinates.
//!
//! * `none` — the deterministic Sobol points (first point is the origin).
//! * `xor` — random digital shift (each coordinate XORed with a random word): keeps every
//!   (t,m,s)-net property, since XOR permutes elementary intervals.
//! * `cp` — Cranley–Patterson rotation (Cranley & Patterson 1976, "Randomization of number
//!   theoretic methods for multiple integration"): add a random shift modulo 1, Cycles'
//!   original scheme. Keeps the lattice structure modulo the shift, but *not* the net
//!   property (a shifted elementary interval straddles two).
//! * `owen` — hash-based nested uniform scrambling (Owen 1995; Laine & Karras 2011; Burley
//!   2020) with Vegdahl's improved hash; `owen-lk` with the original Laine–Karras constants;
//!   `owen-exact` a full per-bit hashed nested scramble (slow reference).
//!
//! Every variant is a pure function of the coordinate and a per-dimension key.

use super::owen;

/// One of the randomisations above.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Randomize {
    None,
    Xor,
    Cp,
    Owen,
    OwenLk,
    OwenExact,
}

impl Randomize {
    pub const ALL: [Randomize; 6] = [
        Randomize::None,
        Randomize::Xor,
        Randomize::Cp,
        Randomize::Owen,
        Randomize::OwenLk,
        Randomize::OwenExact,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Randomize::None => "none",
            Randomize::Xor => "xor",
            Randomize::Cp => "cp",
            Randomize::Owen => "owen",
            Randomize::OwenLk => "owen-lk",
            Randomize::OwenExact => "owen-exact",
        }
    }

    /// Applies the randomisation to coordinate `x` with the per-dimension key `key` (which
    /// must be well mixed, e.g. from [`crate::sampler::hash::derive32`]).
    #[inline(always)]
    pub fn apply(self, x: u32, key: u32) -> u32 {
        match self {
            Randomize::None => x,
            Randomize::Xor => x ^ key,
            Randomize::Cp => x.wrapping_add(key),
            Randomize::Owen => owen::owen_vegdahl(x, key),
            Randomize::OwenLk => owen::owen_lk(x, key),
            Randomize::OwenExact => owen::owen_exact(x, key),
        }
    }
}

impl std::str::FromStr for Randomize {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        Randomize::ALL
            .into_iter()
            .find(|r| r.as_str() == s)
            .ok_or_else(|| {
                crate::Error::Invalid(format!(
                    "unknown Sobol randomisation `{s}`; expected one of none, xor, cp, owen, owen-lk, owen-exact"
                ))
            })
    }
}

impl std::fmt::Display for Randomize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
