//! Mitsuba 3.9.1's `aov` integrator (`src/integrators/aov.cpp`): arbitrary output
//! variables describing the surface each camera ray sees, beside the image of one nested
//! integrator.
//!
//! * **Parameters** (`scene/plugins/integrators.rs`): `aovs`, a list of `<name>:<type>`
//!   pairs (split on `,` and spaces, then on `:`, as Mitsuba's `string::tokenize`), and the
//!   nested integrator (`path` or `direct`) by its name. Mitsuba allows zero or several
//!   nested integrators; ptlab renders exactly one (an error says so otherwise).
//! * **Channels** ([`AovDesc::channel_names`]), exactly as Mitsuba's film holds them and
//!   its `mitsuba scene.xml` writes them to the EXR: `R, G, B` (the nested integrator's
//!   image), then `aov_names()`: `<inner>.R, .G, .B, .A` (the nested image again, with the
//!   inner integrator's validity mask as alpha) and each AOV's channels in the order of
//!   `aovs` — `depth` `.T`; `position`, `geo_normal`, `sh_normal`, `dp_du`, `dp_dv`
//!   `.X .Y .Z`; `uv` `.U .V`; `prim_index`, `shape_index` `.I`.
//! * **Values**: Mitsuba's `sample()` zeroes the surface interaction of a ray that misses
//!   (`dr::masked(si, !si.is_valid()) = zeros`), so every AOV of a miss is 0 (depth too).
//!   `depth` is `si.t`, the distance along the camera ray from where it starts (the near
//!   clip plane, for ptlab's cameras as for Mitsuba's).
//! * **Rendering** (Mitsuba's `AOVIntegrator::render`): the nested integrator renders its
//!   own image (with the same seed), and a second pass over the same camera samples
//!   evaluates the AOVs. In ptlab the first is the ordinary render (the scene's
//!   [`crate::scene::IntegratorDesc::kind`] is the nested integrator's), the second
//!   [`render_aovs`], which draws each sample's film and lens dimensions exactly as the
//!   kernel's pixel loop does ([`super::camera_ray`]), so sample `i` of a pixel is the same
//!   camera ray in both passes.
//! * **Reconstruction filter**: Mitsuba splats every channel, AOVs included, with the
//!   filter's weights and divides by their sum; ptlab reconstructs by filter importance
//!   sampling (the film position is drawn from the filter), so an AOV pixel is the plain
//!   mean of its samples — the same limit, ∫ f(x) v(x) dx / ∫ f(x) dx, as the RGB's.
//!
//! Not supported, and an error naming them: `albedo` (needs a diffuse-reflectance query
//! ptlab's BSDFs do not have), `boundary_test` (Mitsuba's differentiable-rendering edge
//! test), `duv_dx` / `duv_dy` (need ray differentials, which ptlab's cameras do not trace).
//! `shape_index` is ptlab's shape order (meshes, then spheres, then cylinders, each in
//! load order); Mitsuba writes an opaque id there (a registry index or pointer bits), so
//! only its constancy per shape is comparable.

use super::KernelStats;
use crate::film::channels::ChannelFilm;
use crate::math::Vec3;
use crate::sampler::{SampleKey, Sampler};
use crate::scene::render::SurfaceHit;
use crate::scene::{IntegratorKind, Scene};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// One AOV type of Mitsuba's list (those ptlab computes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AovType {
    Depth,
    Position,
    Uv,
    GeoNormal,
    ShNormal,
    DpDu,
    DpDv,
    PrimIndex,
    ShapeIndex,
}

/// Mitsuba's AOV types that ptlab does not compute, with the reason (for the error).
const UNSUPPORTED: &[(&str, &str)] = &[
    (
        "albedo",
        "it needs a diffuse-reflectance query ptlab's BSDFs do not have",
    ),
    (
        "boundary_test",
        "it is Mitsuba's differentiable-rendering edge test",
    ),
    ("duv_dx", "it needs ray differentials"),
    ("duv_dy", "it needs ray differentials"),
];

impl AovType {
    /// Every type ptlab computes, by Mitsuba's name, in Mitsuba's documentation order.
    pub const ALL: [(&'static str, AovType); 9] = [
        ("depth", AovType::Depth),
        ("position", AovType::Position),
        ("uv", AovType::Uv),
        ("geo_normal", AovType::GeoNormal),
        ("sh_normal", AovType::ShNormal),
        ("dp_du", AovType::DpDu),
        ("dp_dv", AovType::DpDv),
        ("prim_index", AovType::PrimIndex),
        ("shape_index", AovType::ShapeIndex),
    ];

    /// The type of Mitsuba name `name`; an error names the supported ones otherwise.
    pub fn parse(name: &str) -> Result<AovType, String> {
        if let Some((_, t)) = Self::ALL.iter().find(|(n, _)| *n == name) {
            return Ok(*t);
        }
        let supported: Vec<&str> = Self::ALL.iter().map(|(n, _)| *n).collect();
        Err(match UNSUPPORTED.iter().find(|(n, _)| *n == name) {
            Some((_, why)) => format!(
                "AOV type \"{name}\" is not supported by ptlab ({why}); supported: {}",
                supported.join(", ")
            ),
            None => format!(
                "invalid AOV type \"{name}\"; expected one of {}",
                supported.join(", ")
            ),
        })
    }

    /// Mitsuba's channel suffixes of this type (`aov.cpp`'s constructor).
    pub fn suffixes(self) -> &'static [&'static str] {
        match self {
            AovType::Depth => &["T"],
            AovType::Position
            | AovType::GeoNormal
            | AovType::ShNormal
            | AovType::DpDu
            | AovType::DpDv => &["X", "Y", "Z"],
            AovType::Uv => &["U", "V"],
            AovType::PrimIndex | AovType::ShapeIndex => &["I"],
        }
    }
}

/// One `<name>:<type>` pair of `aovs`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Aov {
    pub name: String,
    pub ty: AovType,
}

/// The `aov` integrator's own parameters; the nested integrator's are the rest of
/// [`crate::scene::IntegratorDesc`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AovDesc {
    /// The nested integrator's name (its `name` attribute, Mitsuba's `props.objects()` key).
    pub inner: String,
    pub aovs: Vec<Aov>,
}

impl AovDesc {
    /// Parses Mitsuba's `aovs` string: tokens split on `,` and ` ` (empty ones skipped),
    /// each `<name>:<type>`.
    pub fn parse(inner: &str, aovs: &str) -> Result<AovDesc, String> {
        let mut out = Vec::new();
        for token in aovs.split([',', ' ']).filter(|t| !t.is_empty()) {
            let item: Vec<&str> = token.split(':').filter(|t| !t.is_empty()).collect();
            if item.len() != 2 {
                return Err(format!(
                    "invalid AOV specification \"{token}\": expected a <name>:<type> pair"
                ));
            }
            out.push(Aov {
                name: item[0].to_string(),
                ty: AovType::parse(item[1])?,
            });
        }
        Ok(AovDesc {
            inner: inner.to_string(),
            aovs: out,
        })
    }

    /// Mitsuba's `AOVIntegrator::aov_names()`: the nested integrator's RGBA, then the AOVs.
    pub fn aov_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ["R", "G", "B", "A"]
            .iter()
            .map(|c| format!("{}.{c}", self.inner))
            .collect();
        for a in &self.aovs {
            names.extend(a.ty.suffixes().iter().map(|s| format!("{}.{s}", a.name)));
        }
        names
    }

    /// Every channel of the film, in Mitsuba's order: `R, G, B`, then [`Self::aov_names`].
    pub fn channel_names(&self) -> Vec<String> {
        let mut names = vec!["R".to_string(), "G".into(), "B".into()];
        names.extend(self.aov_names());
        names
    }

    /// Channels [`render_aovs`] computes per sample: the inner alpha, then the AOVs (the
    /// film's channels after `R, G, B, <inner>.R, .G, .B`).
    pub fn pass_channel_names(&self) -> Vec<String> {
        self.aov_names().split_off(3)
    }

    /// Number of [`Self::pass_channel_names`].
    pub fn pass_channels(&self) -> usize {
        1 + self
            .aovs
            .iter()
            .map(|a| a.ty.suffixes().len())
            .sum::<usize>()
    }
}

/// The nested integrator's validity mask for a camera ray (the alpha Mitsuba writes to
/// `<inner>.A`), from whether the ray hit a surface:
///
/// * `path` (`path.cpp`): `valid_ray` starts as `!hide_emitters && environment`, and
///   becomes true at the first vertex that continues the path (`depth + 1 < max_depth`), so
///   `max_depth = 0` or `1` leaves a surface hit invalid. (Mitsuba also leaves it false
///   while the sampled lobe is `Null`, a `mask` BSDF's pass-through; ptlab counts those
///   hits as valid.)
/// * `direct` (`direct.cpp`): the camera ray hit a surface, or the environment is visible.
pub fn inner_alpha(scene: &Scene, hit: bool) -> f32 {
    let integ = scene.integrator();
    let env_visible = !integ.hide_emitters && scene.environment().is_some();
    let valid = match integ.kind {
        IntegratorKind::Path => {
            integ.max_depth != 0 && (env_visible || (hit && integ.max_depth != 1))
        }
        IntegratorKind::Direct { .. } => env_visible || hit,
    };
    if valid { 1.0 } else { 0.0 }
}

/// Writes the AOVs of one camera ray's hit (`None`: a miss, all zero) into `out`, in the
/// order of `aovs` ([`AovType::suffixes`] channels each); `shape_prim` is the hit's
/// (shape index, primitive index).
pub fn eval(aovs: &[Aov], hit: Option<(&SurfaceHit, [u32; 2])>, out: &mut [f32]) {
    let mut o = 0;
    for a in aovs {
        let n = a.ty.suffixes().len();
        let v: [f32; 3] = match hit {
            None => [0.0; 3],
            Some((si, [shape, prim])) => {
                let v3 = |v: Vec3| [v.x, v.y, v.z];
                match a.ty {
                    AovType::Depth => [si.t, 0.0, 0.0],
                    AovType::Position => v3(si.p),
                    AovType::GeoNormal => v3(si.ng),
                    AovType::ShNormal => v3(si.frame.n),
                    AovType::DpDu => v3(si.dp_du),
                    AovType::DpDv => v3(si.dp_dv),
                    AovType::Uv => [si.uv.x, si.uv.y, 0.0],
                    AovType::PrimIndex => [prim as f32, 0.0, 0.0],
                    AovType::ShapeIndex => [shape as f32, 0.0, 0.0],
                }
            }
        };
        out[o..o + n].copy_from_slice(&v[..n]);
        o += n;
    }
    debug_assert_eq!(o, out.len());
}

/// Whether any AOV needs the hit's shape and primitive index (a second query).
fn needs_indices(aovs: &[Aov]) -> bool {
    aovs.iter()
        .any(|a| matches!(a.ty, AovType::PrimIndex | AovType::ShapeIndex))
}

/// Samples `samples` of one pixel's AOV channels (inner alpha first), added in index order
/// into `acc` (a [`ChannelFilm`] pixel).
#[allow(clippy::too_many_arguments)]
fn aov_pixel<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    desc: &AovDesc,
    pixel: [u32; 2],
    samples: Range<u32>,
    sum: &mut [f64],
    sum_sq: &mut [f64],
    stats: &mut KernelStats,
) {
    let camera = scene.camera();
    let indices = needs_indices(&desc.aovs);
    let mut v = vec![0f32; desc.pass_channels()];
    for index in samples {
        let key = SampleKey { pixel, index };
        let ray = super::camera_ray(scene, sampler, camera, key);
        stats.rays += 1;
        stats.samples += 1;
        let hit = scene.intersect(&ray);
        v[0] = inner_alpha(scene, hit.is_some());
        let ids = match (&hit, indices) {
            (Some(_), true) => scene.shape_and_primitive(&ray).unwrap_or([0, 0]),
            _ => [0, 0],
        };
        eval(&desc.aovs, hit.as_ref().map(|h| (h, ids)), &mut v[1..]);
        for (c, &x) in v.iter().enumerate() {
            let x = x as f64;
            sum[c] += x;
            sum_sq[c] += x * x;
        }
    }
}

/// The AOV pass of Mitsuba's `AOVIntegrator::render` over samples `samples` of every
/// pixel: a [`ChannelFilm`] of [`AovDesc::pass_channel_names`], each pixel the sum of its
/// samples in index order (rows in parallel on `threads` threads; the result does not
/// depend on the thread count). `None` when the scene's integrator is not `aov`.
pub fn render_aovs<S: Sampler + ?Sized + Sync>(
    scene: &Scene,
    sampler: &S,
    samples: Range<u32>,
    threads: usize,
) -> crate::Result<Option<ChannelFilm>> {
    use rayon::prelude::*;
    let Some(desc) = scene.integrator().aov.as_ref() else {
        return Ok(None);
    };
    let camera = scene.camera();
    let (w, h) = (camera.width, camera.height);
    let mut film = ChannelFilm::new(w, h, desc.pass_channel_names());
    film.count = samples.len() as u32;
    let k = desc.pass_channels();
    let row_len = w as usize * k;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| crate::Error::Invalid(format!("cannot start the AOV pass's threads: {e}")))?;
    pool.install(|| {
        film.sum
            .par_chunks_mut(row_len)
            .zip(film.sum_sq.par_chunks_mut(row_len))
            .enumerate()
            .for_each(|(y, (sum, sum_sq))| {
                let mut stats = KernelStats::default();
                for x in 0..w as usize {
                    let r = x * k..(x + 1) * k;
                    super::with_concrete_sampler(
                        sampler,
                        AovPixel {
                            scene,
                            desc,
                            pixel: [x as u32, y as u32],
                            samples: samples.clone(),
                            sum: &mut sum[r.clone()],
                            sum_sq: &mut sum_sq[r],
                            stats: &mut stats,
                        },
                    );
                }
            });
    });
    Ok(Some(film))
}

/// [`aov_pixel`] waiting for its sampler type ([`super::with_concrete_sampler`]).
struct AovPixel<'a> {
    scene: &'a Scene,
    desc: &'a AovDesc,
    pixel: [u32; 2],
    samples: Range<u32>,
    sum: &'a mut [f64],
    sum_sq: &'a mut [f64],
    stats: &'a mut KernelStats,
}

impl super::SampledJob for AovPixel<'_> {
    type Output = ();
    fn run<S: Sampler + ?Sized>(self, sampler: &S) {
        aov_pixel(
            self.scene,
            sampler,
            self.desc,
            self.pixel,
            self.samples,
            self.sum,
            self.sum_sq,
            self.stats,
        );
    }
}

/// The complete film of an `aov` render, in Mitsuba's channel order
/// ([`AovDesc::channel_names`]): `R, G, B` and `<inner>.R, .G, .B` from the nested
/// integrator's image `rgb` (pixel means), the rest from the AOV pass `aovs`. Returns the
/// channel names and, per channel, the row-major values (means, or standard errors of the
/// mean with `stderr`).
pub fn assemble(
    desc: &AovDesc,
    rgb: &[[f32; 3]],
    aovs: &ChannelFilm,
    stderr: bool,
) -> (Vec<String>, Vec<Vec<f32>>) {
    let names = desc.channel_names();
    let mut channels: Vec<Vec<f32>> = Vec::with_capacity(names.len());
    for _ in 0..2 {
        for c in 0..3 {
            channels.push(rgb.iter().map(|p| p[c]).collect());
        }
    }
    for c in 0..aovs.channels() {
        channels.push(if stderr {
            aovs.std_error_channel(c)
        } else {
            aovs.mean_channel(c)
        });
    }
    debug_assert_eq!(channels.len(), names.len());
    (names, channels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_mitsubas_list_and_names_channels_in_its_order() {
        let d = AovDesc::parse("image", "nn:sh_normal, position:position, depth.y:depth").unwrap();
        assert_eq!(
            d.channel_names(),
            [
                "R",
                "G",
                "B",
                "image.R",
                "image.G",
                "image.B",
                "image.A",
                "nn.X",
                "nn.Y",
                "nn.Z",
                "position.X",
                "position.Y",
                "position.Z",
                "depth.y.T"
            ]
        );
        assert_eq!(d.pass_channels(), d.pass_channel_names().len());
        assert_eq!(d.pass_channel_names()[0], "image.A");
        let all = AovDesc::parse(
            "i",
            "a:uv,b:geo_normal,c:dp_du,d:dp_dv,e:prim_index,f:shape_index",
        )
        .unwrap();
        assert_eq!(all.pass_channels(), 1 + 2 + 3 + 3 + 3 + 1 + 1);
        assert_eq!(all.aov_names()[4..6], ["a.U", "a.V"]);
        assert_eq!(all.aov_names().last().unwrap(), "f.I");
    }

    #[test]
    fn bad_lists_are_errors_naming_the_problem() {
        let e = AovDesc::parse("i", "x:albedo").unwrap_err();
        assert!(e.contains("\"albedo\" is not supported"), "{e}");
        let e = AovDesc::parse("i", "x:colour").unwrap_err();
        assert!(e.contains("invalid AOV type \"colour\""), "{e}");
        assert!(e.contains("sh_normal"), "{e}");
        let e = AovDesc::parse("i", "depth").unwrap_err();
        assert!(e.contains("<name>:<type>"), "{e}");
    }

    #[test]
    fn a_miss_is_zero_in_every_channel() {
        let d = AovDesc::parse("i", "a:depth,b:position,c:uv,d:sh_normal,e:shape_index").unwrap();
        let mut v = vec![f32::NAN; d.pass_channels() - 1];
        eval(&d.aovs, None, &mut v);
        assert!(v.iter().all(|&x| x == 0.0), "{v:?}");
    }
}
