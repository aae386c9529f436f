//! The experiment binaries' TOML configs (`experiments/configs/*.toml`): one table per
//! profile. Kept apart from the binaries so the fuzz target `experiment_config` parses
//! exactly the types the binaries do (`fuzz/fuzz_targets/experiment_config.rs` includes
//! this file by path).

use ptlab::sampler::registry::SamplerConfig;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Parses a config file's text into its profiles; the error carries the TOML line and
/// column and what was expected.
pub fn parse_profiles<P: DeserializeOwned>(
    text: &str,
) -> Result<BTreeMap<String, P>, toml::de::Error> {
    toml::from_str(text)
}

fn one() -> u32 {
    1
}
fn two() -> usize {
    2
}
fn four() -> u32 {
    4
}

/// One profile of `experiments/configs/convergence.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceProfile {
    /// Scene names: `data/scenes/<name>/scene.xml` with reference `data/references/<name>.*`.
    pub scenes: Vec<String>,
    /// Samplers (the library's `SamplerConfig`; `seed` and `spp` are set per replicate).
    pub samplers: Vec<SamplerConfig>,
    /// Largest spp (a power of two); levels are 1, 2, 4, … up to it.
    pub max_spp: u32,
    /// Replicates: seeds `seed0 .. seed0 + replicates`.
    pub replicates: u32,
    #[serde(default)]
    pub seed0: u64,
    /// Render at the reference's resolution divided by this (reference box-filtered).
    #[serde(default = "one")]
    pub downsample: u32,
    /// Worker threads.
    #[serde(default = "two")]
    pub threads: usize,
    /// Slopes are fitted over spp ≥ this (the first samples are pre-asymptotic).
    #[serde(default = "four")]
    pub fit_min_spp: u32,
    /// Largest spp of the fixed-count samplers (`stratified`, `multijitter`, `orthogonal`,
    /// `ldsampler`), which are rendered afresh at each of their valid sample counts up to
    /// it (a prefix of their pattern is not their pattern); default `max_spp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_max_spp: Option<u32>,
}

/// One profile of `experiments/configs/property_a.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropertyAProfile {
    /// Largest prefix checked for property A (analytic check, cheap to 1200 and beyond).
    pub max_d_a: usize,
    /// Largest prefix checked for property A′.
    pub max_d_a_prime: usize,
    pub scene: String,
    /// Sobol randomisation shared by every map (owen: scrambling preserves property A).
    pub randomize: String,
    /// Dimension maps to compare: `identity`, `offset:K`, `list:…`, `auto-fail` or
    /// `auto-pass` (see [`auto_offset`]).
    pub maps: Vec<String>,
    /// Kernel dimensions whose Sobol set is checked (11 = film 2D, lens 2D and the first
    /// bounce's seven: every dimension of a one-bounce path with next-event estimation).
    pub check_dims: usize,
    /// `auto-fail` searches offsets from here.
    #[serde(default)]
    pub search_from: u32,
    pub max_spp: u32,
    pub replicates: u32,
    #[serde(default)]
    pub seed0: u64,
    #[serde(default = "one")]
    pub downsample: u32,
    #[serde(default = "two")]
    pub threads: usize,
    #[serde(default = "four")]
    pub fit_min_spp: u32,
}
