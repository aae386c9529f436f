//! The project's own Sobol sampler (Sobol 1967, "On the distribution of points in a cube
//! and the approximate evaluation of integrals") on the Joe–Kuo D(6) direction numbers
//! (Joe & Kuo 2008): 32-bit, 2^32 points, all 21 201 dimensions.
//!
//! A sample is computed directly from its index (one XOR per set index bit), so it is a pure
//! function of `(pixel, index, dim, seed)`; [`gray`] gives the sequential Gray-code
//! evaluation the point-set tools use. Three independent choices shape a sampler:
//!
//! * **randomisation** ([`Randomize`]): none, xor, cp, owen (and owen-lk / owen-exact);
//! * **per-pixel decorrelation** ([`Decorrelation`]): Burley's shuffled index (Burley 2020
//!   §4: an Owen scramble of the sample index keyed by the pixel, plus per-pixel
//!   randomisation keys), pbrt-v4's ZSobol (Ahmed & Wonka 2020, "Screen-space blue-noise
//!   diffusion of Monte Carlo sampling error via hierarchical ordering of pixels": one global
//!   Morton-ordered index with per-level base-4 digit permutations), or none;
//! * **dimension assignment** ([`DimensionMap`]): which Sobol dimension feeds each kernel
//!   dimension, so experiments can pick sets with or without property A ([`property_a`]).
//!
//! Dimensions are 0-based in this Rust API (0 = van der Corput = Joe–Kuo's dimension 1);
//! every *textual* form (CLI, config, [`DimensionMap`] strings) uses Joe–Kuo's 1-based
//! numbering.

pub mod directions;
pub mod gray;
pub mod owen;
pub mod property_a;
pub mod randomize;
pub mod tvalue;

pub use directions::{BITS, Directions, NUM_DIMENSIONS, directions};
pub use randomize::Randomize;

use super::hash::{derive32, independent_bits, mix64, pixel_hash};
use super::{Padding, SampleKey, Sampler, u32_to_unit_f32, validate_with_padding};

/// Point `index` of (0-based) dimension `dim`, unscrambled, as a 32-bit fixed-point
/// fraction. Panics if `dim ≥ NUM_DIMENSIONS`.
#[inline]
pub fn sobol_u32(index: u32, dim: usize) -> u32 {
    directions().eval(dim, index)
}

/// Direct-index evaluation: the XOR of the direction numbers of the set bits of `index`.
#[inline(always)]
pub fn sobol_with(v: &[u32; BITS], mut index: u32) -> u32 {
    let mut x = 0;
    while index != 0 {
        x ^= v[index.trailing_zeros() as usize];
        index &= index - 1;
    }
    x
}

/// Which Sobol dimension (0-based) feeds kernel dimension `dim`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DimensionMap {
    /// Kernel dim `d` → Sobol dim `d + k` ("skip the first k Sobol dimensions"); `Offset(0)`
    /// is the identity. Text: `identity`, `offset:K`.
    Offset(u32),
    /// Kernel dim `d` → `list[d]`; kernel dims past the list are padded. Text:
    /// `list:1,5,9` with Joe–Kuo's 1-based numbers.
    List(Vec<u32>),
}

impl Default for DimensionMap {
    fn default() -> Self {
        DimensionMap::Offset(0)
    }
}

impl DimensionMap {
    /// The Sobol dimension of kernel dimension `dim`, or `None` where it is padded.
    #[inline(always)]
    pub fn map(&self, dim: u32) -> Option<usize> {
        match self {
            DimensionMap::Offset(k) => {
                let d = dim as u64 + *k as u64;
                (d < NUM_DIMENSIONS as u64).then_some(d as usize)
            }
            DimensionMap::List(l) => l.get(dim as usize).map(|&d| d as usize),
        }
    }
    /// Number of leading kernel dimensions that map to Sobol dimensions.
    pub fn structured(&self) -> u32 {
        match self {
            DimensionMap::Offset(k) => (NUM_DIMENSIONS as u32).saturating_sub(*k),
            DimensionMap::List(l) => l.len() as u32,
        }
    }
    fn check(&self) -> crate::Result<()> {
        match self {
            DimensionMap::Offset(k) if *k as usize >= NUM_DIMENSIONS => {
                Err(crate::Error::Invalid(format!(
                    "dim_map offset {k} leaves no Sobol dimension (the table has {NUM_DIMENSIONS})"
                )))
            }
            DimensionMap::List(l) => match l.iter().find(|&&d| d as usize >= NUM_DIMENSIONS) {
                Some(d) => Err(crate::Error::Invalid(format!(
                    "dim_map lists Sobol dimension {} but the table has {NUM_DIMENSIONS}",
                    d + 1
                ))),
                None if l.is_empty() => Err(crate::Error::Invalid("dim_map list is empty".into())),
                None => Ok(()),
            },
            _ => Ok(()),
        }
    }
}

impl std::str::FromStr for DimensionMap {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        let bad = || {
            crate::Error::Invalid(format!(
                "bad dim_map `{s}`; expected `identity`, `offset:K` or `list:D1,D2,…` (1-based Sobol dimensions)"
            ))
        };
        let m = if s == "identity" {
            DimensionMap::Offset(0)
        } else if let Some(k) = s.strip_prefix("offset:") {
            DimensionMap::Offset(k.trim().parse().map_err(|_| bad())?)
        } else if let Some(l) = s.strip_prefix("list:") {
            let mut v = Vec::new();
            for t in l.split(',') {
                let d: u32 = t.trim().parse().map_err(|_| bad())?;
                if d == 0 {
                    return Err(bad());
                }
                v.push(d - 1);
            }
            DimensionMap::List(v)
        } else {
            return Err(bad());
        };
        m.check()?;
        Ok(m)
    }
}

impl std::fmt::Display for DimensionMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DimensionMap::Offset(0) => f.write_str("identity"),
            DimensionMap::Offset(k) => write!(f, "offset:{k}"),
            DimensionMap::List(l) => {
                f.write_str("list:")?;
                for (i, d) in l.iter().enumerate() {
                    if i > 0 {
                        f.write_str(",")?;
                    }
                    write!(f, "{}", d + 1)?;
                }
                Ok(())
            }
        }
    }
}

impl serde::Serialize for DimensionMap {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for DimensionMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// How the pixels' sample sequences are made to differ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Decorrelation {
    /// Every pixel gets the same points (randomised by the seed only): for point-set tools
    /// and for studying correlated error.
    None,
    /// Burley 2020 §4: the per-pixel key `hash(pixel, seed)` Owen-scrambles the sample index
    /// and keys the randomisation of every dimension. The index scramble is nested from the
    /// *top* index bit down, so it maps indices `0..2^m` onto one aligned block of `2^m`
    /// indices (permuted), and every aligned block of a (t,s)-sequence is a (t,m,s)-net:
    /// each pixel's first `2^m` samples keep the net property.
    #[default]
    Shuffle,
    /// pbrt-v4's `ZSobolSampler` (Ahmed & Wonka 2020): global index
    /// `morton(pixel) · 2^⌈log2 spp⌉ + index` with its base-4 digits permuted, each by one of
    /// the 24 permutations chosen by a hash of the higher digits and the seed, so
    /// neighbouring pixels share one well-distributed point set (blue-noise error).
    /// Deviation from pbrt: pbrt also keys the permutation by the dimension and draws every
    /// dimension from Sobol dimensions 0/1; here the permutation is keyed by the seed only
    /// and dimensions come through the [`DimensionMap`], so `sample_2d` equals two
    /// `sample_1d` and the higher-dimensional Sobol structure survives. Needs the film
    /// resolution; `2·⌈log2 max(w,h)⌉ + ⌈log2 spp⌉ ≤ 32`.
    ZSobol,
}

impl Decorrelation {
    pub fn as_str(self) -> &'static str {
        match self {
            Decorrelation::None => "none",
            Decorrelation::Shuffle => "shuffle",
            Decorrelation::ZSobol => "zsobol",
        }
    }
}

impl std::str::FromStr for Decorrelation {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "none" => Ok(Decorrelation::None),
            "shuffle" => Ok(Decorrelation::Shuffle),
            "zsobol" => Ok(Decorrelation::ZSobol),
            _ => Err(crate::Error::Invalid(format!(
                "unknown decorrelation `{s}`; expected none, shuffle or zsobol"
            ))),
        }
    }
}

/// Everything that defines a [`Sobol`] sampler.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SobolOptions {
    pub randomize: Randomize,
    pub decorrelation: Decorrelation,
    pub dim_map: DimensionMap,
    pub padding: Padding,
    pub seed: u64,
    /// Samples per pixel of the job: only ZSobol needs it (it sizes the index).
    pub spp: u64,
    /// Film resolution: only ZSobol needs it.
    pub resolution: Option<[u32; 2]>,
}

impl Default for SobolOptions {
    fn default() -> Self {
        SobolOptions {
            randomize: Randomize::Owen,
            decorrelation: Decorrelation::Shuffle,
            dim_map: DimensionMap::default(),
            padding: Padding::Independent,
            seed: 0,
            spp: 1 << 32,
            resolution: None,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct ZParams {
    log2_spp: u32,
    base4_digits: u32,
}

/// The Sobol sampler; see the module documentation.
#[derive(Clone, Debug)]
pub struct Sobol {
    table: &'static Directions,
    opts: SobolOptions,
    key: u64,
    z: Option<ZParams>,
}

const SHUFFLE_TAG: u64 = 0x5348_5546_464c_4530;
const PAD_TAG: u64 = 0x5041_4444_494e_4730;
const ZSOBOL_TAG: u64 = 0x5a53_4f42_4f4c_3030;

/// All 24 permutations of four elements (the digit permutations ZSobol chooses from).
const PERMUTATIONS: [[u8; 4]; 24] = [
    [0, 1, 2, 3],
    [0, 1, 3, 2],
    [0, 2, 1, 3],
    [0, 2, 3, 1],
    [0, 3, 2, 1],
    [0, 3, 1, 2],
    [1, 0, 2, 3],
    [1, 0, 3, 2],
    [1, 2, 0, 3],
    [1, 2, 3, 0],
    [1, 3, 2, 0],
    [1, 3, 0, 2],
    [2, 1, 0, 3],
    [2, 1, 3, 0],
    [2, 0, 1, 3],
    [2, 0, 3, 1],
    [2, 3, 0, 1],
    [2, 3, 1, 0],
    [3, 1, 2, 0],
    [3, 1, 0, 2],
    [3, 2, 1, 0],
    [3, 2, 0, 1],
    [3, 0, 2, 1],
    [3, 0, 1, 2],
];

/// Interleaves `x` (even bits) and `y` (odd bits): pbrt's `EncodeMorton2`.
#[inline]
pub fn morton2(x: u32, y: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = v as u64;
        v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        v = (v | (v << 1)) & 0x5555_5555_5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

fn ceil_log2(x: u64) -> u32 {
    if x <= 1 {
        0
    } else {
        64 - (x - 1).leading_zeros()
    }
}

impl Sobol {
    pub fn new(opts: SobolOptions) -> crate::Result<Sobol> {
        opts.dim_map.check()?;
        let z = if opts.decorrelation == Decorrelation::ZSobol {
            let [w, h] = opts.resolution.ok_or_else(|| {
                crate::Error::Invalid("decorrelation `zsobol` needs the film resolution".into())
            })?;
            if w == 0 || h == 0 || opts.spp == 0 {
                return Err(crate::Error::Invalid(format!(
                    "zsobol needs a non-empty film and spp ≥ 1 (got {w}×{h}, spp {})",
                    opts.spp
                )));
            }
            let log2_res = ceil_log2(w.max(h) as u64);
            let log2_spp = ceil_log2(opts.spp);
            let bits = 2 * log2_res + log2_spp;
            if bits > 32 {
                return Err(crate::Error::Invalid(format!(
                    "zsobol needs 2·⌈log2 max(w,h)⌉ + ⌈log2 spp⌉ = 2·{log2_res} + {log2_spp} = {bits} index bits, \
                     but the 32-bit Sobol sequence has 32; lower spp or use decorrelation = \"shuffle\""
                )));
            }
            Some(ZParams {
                log2_spp,
                base4_digits: log2_res + log2_spp.div_ceil(2),
            })
        } else {
            None
        };
        let key = mix64(opts.seed ^ 0x736f_626f_6c5f_7074);
        Ok(Sobol {
            table: directions(),
            opts,
            key,
            z,
        })
    }
    pub fn options(&self) -> &SobolOptions {
        &self.opts
    }
    /// The full configuration, e.g. for provenance.
    pub fn describe(&self) -> String {
        let o = &self.opts;
        format!(
            "sobol(randomize={}, decorrelation={}, dim_map={}, padding={}, seed={})",
            o.randomize.as_str(),
            o.decorrelation.as_str(),
            o.dim_map,
            o.padding.as_str(),
            o.seed
        )
    }

    /// The per-pixel key and the (decorrelated) Sobol index of a sample.
    #[inline(always)]
    fn pixel_index(&self, key: SampleKey) -> (u64, u32) {
        match self.opts.decorrelation {
            Decorrelation::None => (self.key, key.index),
            Decorrelation::Shuffle => {
                let pk = pixel_hash(key.pixel, self.key);
                (pk, owen::owen_vegdahl(key.index, derive32(pk, SHUFFLE_TAG)))
            }
            Decorrelation::ZSobol => (self.key, self.zsobol_index(key)),
        }
    }

    /// pbrt-v4's `ZSobolSampler::GetSampleIndex`, keyed by the seed (see [`Decorrelation`]).
    /// Pixels outside the declared resolution alias onto in-range indices.
    #[inline]
    fn zsobol_index(&self, key: SampleKey) -> u32 {
        let z = self.z.expect("zsobol parameters");
        let zkey = self.key ^ ZSOBOL_TAG;
        let morton = (morton2(key.pixel[0], key.pixel[1]) << z.log2_spp) | key.index as u64;
        let odd = z.log2_spp & 1;
        let mut out = 0u64;
        for i in (odd..z.base4_digits).rev() {
            let shift = 2 * i - odd;
            let digit = (morton >> shift) & 3;
            let higher = morton >> (shift + 2);
            let p = ((mix64(higher ^ zkey) >> 24) % 24) as usize;
            out |= (PERMUTATIONS[p][digit as usize] as u64) << shift;
        }
        if odd == 1 {
            out |= (morton & 1) ^ (mix64((morton >> 1) ^ zkey) & 1);
        }
        out as u32
    }

    /// The 32-bit coordinate of kernel dimension `dim` of `key` (padding included).
    #[inline(always)]
    pub fn sample_bits(&self, key: SampleKey, dim: u32) -> u32 {
        let (pk, index) = self.pixel_index(key);
        self.bits_at(key, pk, index, dim)
    }

    #[inline(always)]
    fn bits_at(&self, key: SampleKey, pk: u64, index: u32, dim: u32) -> u32 {
        match self.opts.dim_map.map(dim) {
            Some(sd) => {
                let x = self.table.eval(sd, index);
                self.opts.randomize.apply(x, derive32(pk, sd as u64))
            }
            None => independent_bits(pixel_hash(key.pixel, self.key ^ PAD_TAG), key.index, dim),
        }
    }
}

impl Sampler for Sobol {
    fn name(&self) -> String {
        "sobol".into()
    }
    fn max_samples(&self) -> u64 {
        match self.z {
            Some(z) => 1 << z.log2_spp,
            None => 1 << 32,
        }
    }
    fn max_dimensions(&self) -> u32 {
        self.opts.dim_map.structured()
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        u32_to_unit_f32(self.sample_bits(key, dim))
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        let (pk, index) = self.pixel_index(key);
        [
            u32_to_unit_f32(self.bits_at(key, pk, index, dim)),
            u32_to_unit_f32(self.bits_at(key, pk, index, dim + 1)),
        ]
    }
    #[inline]
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        let (pk, index) = self.pixel_index(key);
        std::array::from_fn(|i| u32_to_unit_f32(self.bits_at(key, pk, index, dim + i as u32)))
    }
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        validate_with_padding(self, self.opts.padding, spp, dims)
    }
}

#[cfg(test)]
pub(crate) mod tests;
