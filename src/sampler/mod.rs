//! The `Sampler` seam: which numbers feed the kernel.
//!
//! A sampler is a pure function of `(pixel, sample index, dimension)` plus the seed it was
//! built with — like Cycles' `path_rng_1D(rng_hash, sample, dimension)` and pbrt-v4's
//! `StartPixelSample(p, index, dim)` — so a sample's numbers never depend on which thread or
//! rank renders it, or in what order. Samplers hold no mutable state and never allocate.

pub mod burley;
pub mod discrepancy;
pub mod halton;
pub mod hash;
pub mod independent;
pub mod ldsampler;
pub mod multijitter;
pub mod orthogonal;
pub mod registry;
pub mod sobol;
pub mod stratified;
pub mod tools;

use crate::scene::SceneSamplerParams;
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::scene::props::Props;
pub use burley::Burley;
pub use halton::Halton;
pub use independent::Independent;
pub use ldsampler::LdSampler;
pub use multijitter::Multijitter;
pub use orthogonal::Orthogonal;
pub use registry::{AnySampler, SamplerConfig, build, list};
pub use sobol::Sobol;
pub use stratified::Stratified;

/// Mitsuba's sampler plugins by name (the unsupported-plugin error's list), each
/// constructor beside its implementation; they give the scene's sample count and
/// parameters, and the name selects the ptlab sampler of the same name ([`registry`]).
pub(crate) static PLUGINS: Registry<Ctor<(u32, SceneSamplerParams)>> = Registry {
    kind: "sampler",
    plugins: &[
        ("independent", independent::from_props),
        ("stratified", stratified::from_props),
        ("multijitter", multijitter::from_props),
        ("orthogonal", orthogonal::from_props),
        ("ldsampler", ldsampler::from_props),
    ],
    first: &[],
    also: &[],
};

/// What Mitsuba's `Sampler` base class reads for every sampler (`src/render/sampler.cpp`):
/// `sample_count` (default 4) and `seed` (default 0, non-negative here).
pub(crate) fn base_params(p: &Props<'_>) -> crate::Result<(u32, SceneSamplerParams)> {
    let spp = p.int_or("sample_count", 4)?;
    if !(1..=u32::MAX as i64).contains(&spp) {
        return Err(p.err(format!(
            "sample_count = {spp} is out of range (expected 1 to {})",
            u32::MAX
        )));
    }
    let mut params = SceneSamplerParams::default();
    if let Some(seed) = p.int("seed")? {
        if seed < 0 {
            return Err(p.err(format!("seed = {seed} must be non-negative")));
        }
        params.seed = seed as u64;
    }
    Ok((spp as u32, params))
}

/// What a sampler with a finite structured dimension count does beyond it.
///
/// The kernel asks for `4 + 7·max_depth` dimensions, and for `u32::MAX` when the depth is
/// unbounded. Mitsuba 3 and pbrt-v4 both *pad*: dimensions past the structured ones are
/// filled with independent values, which keeps the estimator unbiased and only loses the
/// stratification of those (deep, low-contribution) dimensions. Padding is the default
/// here too, but it is an explicit, recorded choice: with [`Padding::Error`] a job that
/// needs more dimensions than the sampler structures is refused by [`Sampler::validate`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Padding {
    /// Dimensions beyond the structured ones get independent hashed values of
    /// `(pixel, index, dim, seed)` (for `burley`: freshly seeded 4D sets, Burley 2020 §5).
    #[default]
    Independent,
    /// Dimensions beyond the structured ones are a validation error.
    Error,
}

impl std::str::FromStr for Padding {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "independent" | "pad" => Ok(Padding::Independent),
            "error" => Ok(Padding::Error),
            _ => Err(crate::Error::Invalid(format!(
                "unknown padding `{s}`; expected `independent` or `error`"
            ))),
        }
    }
}

impl Padding {
    pub fn as_str(self) -> &'static str {
        match self {
            Padding::Independent => "independent",
            Padding::Error => "error",
        }
    }
}

/// The shared body of `validate` for samplers with a padding policy: the sample count is a
/// hard limit (indices past it would wrap around onto other samples), the dimension count
/// only when the policy is [`Padding::Error`].
pub(crate) fn validate_with_padding<S: Sampler + ?Sized>(
    s: &S,
    padding: Padding,
    spp: u64,
    dims: u32,
) -> crate::Result<()> {
    if spp > s.max_samples() {
        return Err(crate::Error::Invalid(format!(
            "sampler `{}` supports at most {} samples per pixel, {} requested",
            s.name(),
            s.max_samples(),
            spp
        )));
    }
    if dims > s.max_dimensions() && padding == Padding::Error {
        let need = if dims == u32::MAX {
            "unbounded (max_depth = -1)".to_string()
        } else {
            dims.to_string()
        };
        return Err(crate::Error::Invalid(format!(
            "sampler `{}` structures {} dimensions, the job needs {}; \
             use padding = \"independent\" to pad with independent values",
            s.name(),
            s.max_dimensions(),
            need
        )));
    }
    Ok(())
}

/// Identifies one sample of one pixel. `pixel` is in film coordinates (x right, y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleKey {
    pub pixel: [u32; 2],
    pub index: u32,
}

/// A stateless generator of sample values in `[0, 1)`.
pub trait Sampler: Send + Sync {
    /// Short name as used on the command line (`independent`, `sobol`, …).
    fn name(&self) -> String;
    /// Largest supported number of samples per pixel (exclusive bound on `index`).
    fn max_samples(&self) -> u64;
    /// Number of dimensions with the sampler's own structure; beyond it the sampler either
    /// pads with independent values (documented per sampler) or [`Sampler::validate`] fails.
    fn max_dimensions(&self) -> u32;
    /// The value of dimension `dim` of sample `key`, in `[0, 1)`.
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32;
    /// Dimensions `dim` and `dim + 1` together (samplers with 2D structure override this).
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        [self.sample_1d(key, dim), self.sample_1d(key, dim + 1)]
    }
    /// Dimensions `dim .. dim + 4` together (samplers with 4D structure, like `burley`,
    /// override this; the default is two 2D draws).
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        let [a, b] = self.sample_2d(key, dim);
        let [c, d] = self.sample_2d(key, dim + 2);
        [a, b, c, d]
    }
    /// This sampler as the [`AnySampler`] enum, if it is one (`None` for every concrete
    /// sampler). The kernel asks once per pixel and, for the enum, runs its sample loop
    /// monomorphised for the variant ([`AnySampler::visit`]) instead of matching on the
    /// variant at every one of the path's draws; the values drawn are the same calls, so
    /// images are bit-identical either way.
    #[inline]
    fn as_any_sampler(&self) -> Option<&AnySampler> {
        None
    }
    /// Checks that a job with `spp` samples per pixel (indices `0..spp`) and `dims`
    /// dimensions per sample is within this sampler's limits; a clear error otherwise.
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        if spp > self.max_samples() {
            return Err(crate::Error::Invalid(format!(
                "sampler `{}` supports at most {} samples per pixel, {} requested",
                self.name(),
                self.max_samples(),
                spp
            )));
        }
        if dims > self.max_dimensions() {
            return Err(crate::Error::Invalid(format!(
                "sampler `{}` supports at most {} dimensions, the job needs {}",
                self.name(),
                self.max_dimensions(),
                dims
            )));
        }
        Ok(())
    }
}

impl<S: Sampler + ?Sized> Sampler for &S {
    fn name(&self) -> String {
        (**self).name()
    }
    fn max_samples(&self) -> u64 {
        (**self).max_samples()
    }
    fn max_dimensions(&self) -> u32 {
        (**self).max_dimensions()
    }
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        (**self).sample_1d(key, dim)
    }
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        (**self).sample_2d(key, dim)
    }
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        (**self).sample_4d(key, dim)
    }
    fn as_any_sampler(&self) -> Option<&AnySampler> {
        (**self).as_any_sampler()
    }
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        (**self).validate(spp, dims)
    }
}

/// A computation generic over the concrete sampler type, run by [`AnySampler::visit`] with
/// the variant the enum holds (Rust closures cannot be generic, so this is a trait).
pub trait SamplerVisitor {
    type Output;
    fn visit<S: Sampler>(self, sampler: &S) -> Self::Output;
}

/// Converts the top 24 bits of a 32-bit integer to a float in `[0, 1)` exactly
/// (never rounds up to 1.0).
#[inline]
pub fn u32_to_unit_f32(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}
