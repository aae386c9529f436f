//! Samplers by name: configuration, construction and enum dispatch.
//!
//! [`AnySampler`] implements [`Sampler`] by `match` rather than `dyn`, so a kernel generic
//! over `S: Sampler` gets one monomorphised, inlinable copy for all samplers (a virtual call
//! per dimension would dominate the cost of a Sobol sample). The kernel goes one step
//! further: it asks [`Sampler::as_any_sampler`] once per pixel and runs the pixel's sample
//! loop through [`AnySampler::visit`], so the loop is compiled per concrete sampler and no
//! draw matches on the variant at all.

use super::halton::{self, Halton, HaltonRandomize};
use super::sobol::{Decorrelation, DimensionMap, Randomize, Sobol, SobolOptions};
use super::{
    Burley, Independent, LdSampler, Multijitter, Orthogonal, Padding, SampleKey, Sampler,
    Stratified,
};

/// Everything needed to build a sampler. Serialised with serde (TOML in experiment
/// configs, JSON in provenance); every field but `name` has a default.
///
/// * `name`: `independent`, `sobol`, `burley`, `stratified`, `halton` (see [`list`]);
/// * `randomize`: sobol `none|xor|cp|owen|owen-lk|owen-exact` (default `owen`); halton
///   `none|permute-digits|owen` (default `owen`); burley only `owen`;
/// * `decorrelation`: sobol `none|shuffle|zsobol` (default `shuffle`); burley only
///   `shuffle`;
/// * `dim_map` (sobol only): `identity`, `offset:K`, `list:1,5,9` (1-based Sobol dims);
/// * `padding`: `independent` (default) or `error`, for dimensions past the structured ones;
/// * `seed`; `spp` (stratified: must be a perfect square; zsobol: sizes the index);
/// * `resolution` `[w, h]` (zsobol only);
/// * `jitter` (stratified, multijitter, orthogonal; default true) and `strength`
///   (orthogonal; default 2): Mitsuba's parameters of those samplers.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplerConfig {
    pub name: String,
    pub randomize: Option<String>,
    pub decorrelation: Option<String>,
    pub dim_map: Option<DimensionMap>,
    pub padding: Padding,
    pub seed: u64,
    pub spp: u64,
    pub resolution: Option<[u32; 2]>,
    pub jitter: Option<bool>,
    pub strength: Option<u32>,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        SamplerConfig {
            name: "independent".into(),
            randomize: None,
            decorrelation: None,
            dim_map: None,
            padding: Padding::Independent,
            seed: 0,
            spp: 16,
            resolution: None,
            jitter: None,
            strength: None,
        }
    }
}

impl SamplerConfig {
    /// Do the points of sample `i` depend on the total spp? Then an `n`-sample prefix of a
    /// longer render is not an `n`-sample render, and a render cannot be continued:
    /// Mitsuba's fixed-count samplers build one pattern per sample count, and ZSobol sizes
    /// its global index by it.
    pub fn pattern_depends_on_spp(&self) -> bool {
        matches!(
            self.name.as_str(),
            "stratified" | "multijitter" | "orthogonal" | "ldsampler"
        ) || self.decorrelation.as_deref() == Some("zsobol")
    }

    /// A configuration with the defaults for sampler `name` (16 spp; 25 for `orthogonal`,
    /// whose sample count must be a prime power).
    pub fn named(name: &str) -> Self {
        SamplerConfig {
            name: name.into(),
            spp: if name == "orthogonal" { 25 } else { 16 },
            ..Default::default()
        }
    }
}

/// How a render chooses its sampler, as `ptlab render` and the Python module's
/// `Scene.render` both do: `--sampler`/`--seed` when given; otherwise the scene's own
/// `<sampler>` (type, `seed`, `jitter`, `strength`), as Mitsuba renders a scene.
#[derive(Clone, Debug)]
pub struct RenderSampler<'a> {
    /// `--sampler` (None: the scene's).
    pub sampler: Option<&'a str>,
    /// `--seed` (None: the scene sampler's `seed` when the scene's sampler is used, else 0).
    pub seed: Option<u64>,
    /// The scene's `<sampler>` type and parameters.
    pub scene_sampler: &'a str,
    pub scene_params: &'a crate::scene::SceneSamplerParams,
    pub randomize: Option<&'a str>,
    pub decorrelation: Option<&'a str>,
    pub dim_map: Option<DimensionMap>,
}

impl RenderSampler<'_> {
    /// Is the scene's `<sampler>` the one used (provenance says so)?
    pub fn from_scene(&self) -> bool {
        self.sampler.is_none()
    }

    /// The sampler seed.
    pub fn seed(&self) -> u64 {
        match (self.seed, self.from_scene()) {
            (Some(s), _) => s,
            (None, true) => self.scene_params.seed,
            (None, false) => 0,
        }
    }

    /// The configuration of a render of `spp` samples per pixel on a `width`×`height`
    /// film. Only ZSobol's global index depends on the film size, so only it is given the
    /// resolution; Mitsuba's `jitter`/`strength` come with the scene's sampler only.
    pub fn config(&self, spp: u32, [width, height]: [u32; 2]) -> SamplerConfig {
        let from_scene = self.from_scene();
        SamplerConfig {
            name: self.sampler.unwrap_or(self.scene_sampler).into(),
            jitter: if from_scene {
                self.scene_params.jitter
            } else {
                None
            },
            strength: if from_scene {
                self.scene_params.strength
            } else {
                None
            },
            randomize: self.randomize.map(str::to_string),
            decorrelation: self.decorrelation.map(str::to_string),
            dim_map: self.dim_map.clone(),
            seed: self.seed(),
            spp: spp as u64,
            resolution: (self.decorrelation == Some("zsobol")).then_some([width, height]),
            ..SamplerConfig::default()
        }
    }
}

/// One of the samplers; implements [`Sampler`] by enum dispatch.
#[derive(Clone, Debug)]
pub enum AnySampler {
    Independent(Independent),
    Sobol(Sobol),
    Burley(Burley),
    Stratified(Stratified),
    Halton(Halton),
    Multijitter(Multijitter),
    Orthogonal(Orthogonal),
    LdSampler(LdSampler),
}

macro_rules! dispatch {
    ($self:ident, $s:ident => $e:expr) => {
        match $self {
            AnySampler::Independent($s) => $e,
            AnySampler::Sobol($s) => $e,
            AnySampler::Burley($s) => $e,
            AnySampler::Stratified($s) => $e,
            AnySampler::Halton($s) => $e,
            AnySampler::Multijitter($s) => $e,
            AnySampler::Orthogonal($s) => $e,
            AnySampler::LdSampler($s) => $e,
        }
    };
}

impl AnySampler {
    /// Runs `v` with the concrete sampler this enum holds: one match, then code
    /// monomorphised for that sampler (the kernel's per-pixel sample loop, so the path's
    /// draws inline instead of each matching on the variant).
    #[inline]
    pub fn visit<V: super::SamplerVisitor>(&self, v: V) -> V::Output {
        dispatch!(self, s => v.visit(s))
    }

    /// The full configuration in one line, for provenance and logs.
    pub fn describe(&self) -> String {
        match self {
            AnySampler::Independent(s) => format!("independent(seed={})", s.seed()),
            AnySampler::Sobol(s) => s.describe(),
            AnySampler::Burley(s) => s.describe(),
            AnySampler::Stratified(s) => s.describe(),
            AnySampler::Halton(s) => s.describe(),
            AnySampler::Multijitter(s) => s.describe(),
            AnySampler::Orthogonal(s) => s.describe(),
            AnySampler::LdSampler(s) => s.describe(),
        }
    }
}

impl Sampler for AnySampler {
    fn name(&self) -> String {
        dispatch!(self, s => s.name())
    }
    fn max_samples(&self) -> u64 {
        dispatch!(self, s => s.max_samples())
    }
    fn max_dimensions(&self) -> u32 {
        dispatch!(self, s => s.max_dimensions())
    }
    #[inline]
    fn sample_1d(&self, key: SampleKey, dim: u32) -> f32 {
        dispatch!(self, s => s.sample_1d(key, dim))
    }
    #[inline]
    fn sample_2d(&self, key: SampleKey, dim: u32) -> [f32; 2] {
        dispatch!(self, s => s.sample_2d(key, dim))
    }
    #[inline]
    fn sample_4d(&self, key: SampleKey, dim: u32) -> [f32; 4] {
        dispatch!(self, s => s.sample_4d(key, dim))
    }
    #[inline]
    fn as_any_sampler(&self) -> Option<&AnySampler> {
        Some(self)
    }
    fn validate(&self, spp: u64, dims: u32) -> crate::Result<()> {
        dispatch!(self, s => s.validate(spp, dims))
    }
}

fn no_option(
    sampler: &str,
    option: &str,
    value: &Option<impl std::fmt::Display>,
) -> crate::Result<()> {
    match value {
        Some(v) => Err(crate::Error::Invalid(format!(
            "sampler `{sampler}` has no option `{option}` (got `{v}`)"
        ))),
        None => Ok(()),
    }
}

fn only(sampler: &str, option: &str, value: &Option<String>, allowed: &str) -> crate::Result<()> {
    match value.as_deref() {
        Some(v) if v != allowed => Err(crate::Error::Invalid(format!(
            "sampler `{sampler}` supports only {option} = `{allowed}` (got `{v}`)"
        ))),
        _ => Ok(()),
    }
}

/// Builds the sampler `cfg` describes; every unknown name or unsupported option is an error
/// saying what is accepted.
pub fn build(cfg: &SamplerConfig) -> crate::Result<AnySampler> {
    let n = cfg.name.as_str();
    if !["stratified", "multijitter", "orthogonal"].contains(&n) {
        no_option(n, "jitter", &cfg.jitter)?;
    }
    if n != "orthogonal" {
        no_option(n, "strength", &cfg.strength)?;
    }
    let plain = |n: &str| -> crate::Result<()> {
        no_option(n, "randomize", &cfg.randomize)?;
        no_option(n, "decorrelation", &cfg.decorrelation)?;
        no_option(n, "dim_map", &cfg.dim_map)?;
        no_option(n, "resolution", &cfg.resolution.map(|r| format!("{r:?}")))
    };
    Ok(match n {
        "independent" => {
            no_option(n, "randomize", &cfg.randomize)?;
            no_option(n, "decorrelation", &cfg.decorrelation)?;
            no_option(n, "dim_map", &cfg.dim_map)?;
            no_option(n, "resolution", &cfg.resolution.map(|r| format!("{r:?}")))?;
            AnySampler::Independent(Independent::new(cfg.seed))
        }
        "sobol" => {
            let randomize = match &cfg.randomize {
                Some(r) => r.parse::<Randomize>()?,
                None => Randomize::Owen,
            };
            let decorrelation = match &cfg.decorrelation {
                Some(d) => d.parse::<Decorrelation>()?,
                None => Decorrelation::Shuffle,
            };
            if decorrelation != Decorrelation::ZSobol {
                no_option(
                    "sobol (without zsobol)",
                    "resolution",
                    &cfg.resolution.map(|r| format!("{r:?}")),
                )?;
            }
            AnySampler::Sobol(Sobol::new(SobolOptions {
                randomize,
                decorrelation,
                dim_map: cfg.dim_map.clone().unwrap_or_default(),
                padding: cfg.padding,
                seed: cfg.seed,
                spp: cfg.spp,
                resolution: cfg.resolution,
            })?)
        }
        "burley" => {
            only(n, "randomize", &cfg.randomize, "owen")?;
            only(n, "decorrelation", &cfg.decorrelation, "shuffle")?;
            no_option(n, "dim_map", &cfg.dim_map)?;
            no_option(n, "resolution", &cfg.resolution.map(|r| format!("{r:?}")))?;
            AnySampler::Burley(Burley::new(cfg.seed, cfg.padding))
        }
        "stratified" => {
            no_option(n, "randomize", &cfg.randomize)?;
            no_option(n, "decorrelation", &cfg.decorrelation)?;
            no_option(n, "dim_map", &cfg.dim_map)?;
            no_option(n, "resolution", &cfg.resolution.map(|r| format!("{r:?}")))?;
            AnySampler::Stratified(
                Stratified::new(cfg.spp, cfg.seed)?.with_jitter(cfg.jitter.unwrap_or(true)),
            )
        }
        "multijitter" => {
            plain(n)?;
            AnySampler::Multijitter(Multijitter::new(
                cfg.spp,
                cfg.jitter.unwrap_or(true),
                cfg.seed,
            )?)
        }
        "orthogonal" => {
            plain(n)?;
            AnySampler::Orthogonal(Orthogonal::new(
                cfg.spp,
                cfg.strength.unwrap_or(2),
                cfg.jitter.unwrap_or(true),
                cfg.seed,
            )?)
        }
        "ldsampler" => {
            plain(n)?;
            AnySampler::LdSampler(LdSampler::new(cfg.spp, cfg.seed)?)
        }
        "halton" => {
            let r = match &cfg.randomize {
                Some(r) => r.parse::<HaltonRandomize>()?,
                None => HaltonRandomize::Owen,
            };
            no_option(n, "decorrelation", &cfg.decorrelation)?;
            no_option(n, "dim_map", &cfg.dim_map)?;
            no_option(n, "resolution", &cfg.resolution.map(|r| format!("{r:?}")))?;
            AnySampler::Halton(Halton::new(r, cfg.padding, cfg.seed))
        }
        _ => {
            let names: Vec<&str> = list().into_iter().map(|(n, _)| n).collect();
            return Err(crate::Error::Invalid(format!(
                "unknown sampler `{n}`; expected one of {}",
                names.join(", ")
            )));
        }
    })
}

/// `(name, description with limits)` of every sampler, for `ptlab sampler list`.
pub fn list() -> Vec<(&'static str, &'static str)> {
    let _ = halton::DIMENSIONS; // the limit quoted below
    vec![
        (
            "independent",
            "counter-based independent uniforms (rand-seeded hash of pixel, index, dim); \
             2^32 samples, unlimited dimensions",
        ),
        (
            "sobol",
            "own Sobol on Joe–Kuo D(6), 32-bit: 2^32 samples, 21201 dimensions (then padding); \
             randomize none|xor|cp|owen|owen-lk|owen-exact (default owen); decorrelation \
             shuffle|zsobol|none (default shuffle; zsobol needs resolution, 2·log2(res)+log2(spp) ≤ 32); \
             dim_map identity|offset:K|list:…",
        ),
        (
            "burley",
            "sobol_burley crate: Owen-scrambled shuffled Sobol, 2^16 samples, 256 dimensions \
             in 4D sets, then Burley's padding (reseeded 4D sets)",
        ),
        (
            "stratified",
            "jittered strata with per-dimension random permutations (Mitsuba's stratified); \
             spp must be a perfect square, at most spp samples, unlimited dimensions",
        ),
        (
            "halton",
            "Halton in the first 1000 prime bases, randomize owen|permute-digits|none \
             (default owen), keyed per pixel; 2^32 samples, 1000 dimensions (then padding)",
        ),
        (
            "multijitter",
            "Mitsuba's correlated multi-jittered (Kensler 2013): 1D strata and an m×n grid \
             (m·n = spp) with Latin-hypercube coordinates; jitter; at most spp samples, \
             unlimited dimensions",
        ),
        (
            "orthogonal",
            "Mitsuba's orthogonal-array sampler (Jarosz et al. 2019; Bose, Bush): spp = p^strength \
             for a prime p, strength (default 2), jitter; at most spp samples, unlimited dimensions",
        ),
        (
            "ldsampler",
            "Mitsuba's ldsampler (Kollig–Keller padded (0,2)-sequence: scrambled, per-dimension \
             shuffled van der Corput × Sobol); spp a power of four; at most spp samples, \
             unlimited dimensions",
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The render's sampler: the explicit one with its seed, else the scene's with the
    /// scene's seed, jitter and strength; the film size only for ZSobol (the one sampler
    /// whose index depends on it).
    #[test]
    fn render_config() {
        let params = crate::scene::SceneSamplerParams {
            seed: 7,
            jitter: Some(false),
            strength: Some(3),
        };
        let explicit = RenderSampler {
            sampler: Some("sobol"),
            seed: Some(3),
            scene_sampler: "orthogonal",
            scene_params: &params,
            randomize: Some("xor"),
            decorrelation: None,
            dim_map: None,
        };
        assert_eq!(
            explicit.config(16, [8, 4]),
            SamplerConfig {
                name: "sobol".into(),
                randomize: Some("xor".into()),
                seed: 3,
                spp: 16,
                ..SamplerConfig::default()
            }
        );
        let unseeded = RenderSampler {
            seed: None,
            ..explicit.clone()
        };
        assert_eq!(unseeded.seed(), 0);
        let scene = RenderSampler {
            sampler: None,
            seed: None,
            randomize: None,
            ..explicit.clone()
        };
        assert_eq!(
            scene.config(27, [8, 4]),
            SamplerConfig {
                name: "orthogonal".into(),
                seed: 7,
                spp: 27,
                jitter: Some(false),
                strength: Some(3),
                ..SamplerConfig::default()
            }
        );
        let z = RenderSampler {
            decorrelation: Some("zsobol"),
            randomize: None,
            ..explicit
        }
        .config(4, [8, 4]);
        assert_eq!(z.resolution, Some([8, 4]));
        assert_eq!(z.decorrelation.as_deref(), Some("zsobol"));
    }

    /// Every listed sampler builds with its defaults (stratified with a square spp) and
    /// accepts an unbounded-depth job under the default padding.
    #[test]
    fn every_listed_sampler_builds() {
        for (name, _) in list() {
            let s = build(&SamplerConfig::named(name)).unwrap();
            assert_eq!(s.name(), name);
            s.validate(16, u32::MAX).unwrap();
            let u = s.sample_2d(
                SampleKey {
                    pixel: [1, 2],
                    index: 3,
                },
                4,
            );
            assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
        }
    }

    /// Bad configurations are clear errors.
    #[test]
    fn bad_configs_are_errors() {
        let err = |c: SamplerConfig| build(&c).unwrap_err().to_string();
        assert!(err(SamplerConfig::named("sobel")).contains("unknown sampler `sobel`"));
        let mut c = SamplerConfig::named("sobol");
        c.randomize = Some("scramble".into());
        assert!(err(c).contains("owen-lk"));
        let mut c = SamplerConfig::named("independent");
        c.randomize = Some("owen".into());
        assert!(err(c).contains("no option `randomize`"));
        let mut c = SamplerConfig::named("stratified");
        c.spp = 8;
        assert!(err(c).contains("perfect-square"));
        let mut c = SamplerConfig::named("burley");
        c.randomize = Some("xor".into());
        assert!(err(c).contains("only randomize"));
    }

    /// The configuration round-trips through TOML and JSON, and unknown keys are refused.
    #[test]
    fn config_serde() {
        let t = r#"
            name = "sobol"
            randomize = "xor"
            decorrelation = "zsobol"
            dim_map = "list:1,2,5"
            padding = "error"
            seed = 9
            spp = 64
            resolution = [320, 240]
        "#;
        let c: SamplerConfig = toml::from_str(t).unwrap();
        assert_eq!(c.dim_map, Some(DimensionMap::List(vec![0, 1, 4])));
        assert_eq!(c.padding, Padding::Error);
        let s = build(&c).unwrap();
        assert!(s.describe().contains("zsobol"), "{}", s.describe());
        let j = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<SamplerConfig>(&j).unwrap(), c);
        assert!(toml::from_str::<SamplerConfig>("nam = \"sobol\"").is_err());
        assert!(toml::from_str::<SamplerConfig>("dim_map = \"list:0\"").is_err());
    }

    /// Enum dispatch returns exactly what the inner sampler returns.
    #[test]
    fn dispatch_is_transparent() {
        let mut c = SamplerConfig::named("sobol");
        c.seed = 4;
        let any = build(&c).unwrap();
        let AnySampler::Sobol(inner) = &any else {
            panic!()
        };
        let k = SampleKey {
            pixel: [9, 8],
            index: 7,
        };
        for d in 0..30 {
            assert_eq!(
                any.sample_1d(k, d).to_bits(),
                inner.sample_1d(k, d).to_bits()
            );
        }
    }
}
