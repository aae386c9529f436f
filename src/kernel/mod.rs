//! The one path-tracing kernel every sampler and scheduler feeds.
//!
//! The kernel knows nothing about threads: a scheduler calls [`render_rect`] (or
//! [`render_pixel`]) for disjoint pixel sets and sample ranges. Each pixel adds its samples
//! one at a time in index order into its own accumulator, so the result depends only on the
//! job, never on who rendered what when.

pub mod aov;
pub mod capture;
pub mod dims;
pub mod direct;
pub mod path;
pub mod stream;

use crate::film::{PixelAccum, Rect};
use crate::sampler::{SampleKey, Sampler, SamplerVisitor};
use crate::scene::camera::RayGen;
use crate::scene::{Camera, IntegratorKind, Scene};
use std::ops::Range;

/// Counters a kernel call adds to; schedulers sum them per work unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct KernelStats {
    /// Camera samples traced.
    pub samples: u64,
    /// Closest-hit rays.
    pub rays: u64,
    /// Shadow (occlusion) rays.
    pub shadow_rays: u64,
    /// Samples whose radiance was NaN or infinite (dropped from the image).
    pub nonfinite: u64,
}

impl KernelStats {
    pub fn add(&mut self, o: &KernelStats) {
        self.samples += o.samples;
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
        self.nonfinite += o.nonfinite;
    }
    pub fn total_rays(&self) -> u64 {
        self.rays + self.shadow_rays
    }
}

/// Checks that the sampler can serve this job (sample count, dimension count).
pub fn validate_job<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    spp_end: u32,
) -> crate::Result<()> {
    sampler.validate(spp_end as u64, dims::dimensions_for(scene.integrator()))
}

/// Renders samples `samples` of pixel `pixel`, adding them in order into `acc`.
#[inline]
pub fn render_pixel<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &mut PixelAccum,
    stats: &mut KernelStats,
) {
    render_pixel_with_camera(scene, sampler, scene.camera(), pixel, samples, acc, stats);
}

/// Renders every pixel of `rect` (row-major into `out`, which holds `rect.area()`
/// accumulators that may already contain earlier samples).
pub fn render_rect<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    rect: Rect,
    samples: Range<u32>,
    out: &mut [PixelAccum],
    stats: &mut KernelStats,
) {
    render_rect_with_camera(scene, sampler, scene.camera(), rect, samples, out, stats);
}

/// [`render_pixel`] through `camera` instead of the scene's own camera.
///
/// For the interactive mode's scripted orbit: the [`Scene`] (and its camera) is immutable
/// and shared by every worker, so a moving camera is passed alongside it rather than
/// rebuilt into the scene. [`render_pixel`] is this with the scene's camera.
#[inline]
pub fn render_pixel_with_camera<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &mut PixelAccum,
    stats: &mut KernelStats,
) {
    render_pixel_logged(
        scene,
        sampler,
        camera,
        pixel,
        samples,
        acc,
        stats,
        &mut capture::NoLog,
    );
}

/// [`render_pixel_with_camera`] reporting every traced ray to `log` ([`capture`]).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_pixel_logged<S: Sampler + ?Sized, L: capture::RayLog>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &mut PixelAccum,
    stats: &mut KernelStats,
    log: &mut L,
) {
    with_concrete_sampler(
        sampler,
        RectSamples {
            scene,
            camera,
            rect: Rect::new(pixel[0], pixel[1], pixel[0] + 1, pixel[1] + 1),
            samples,
            out: std::slice::from_mut(acc),
            stats,
            log,
        },
    );
}

/// Work over one pixel's samples that wants its sampler's concrete type: see
/// [`with_concrete_sampler`].
pub(crate) trait SampledJob {
    type Output;
    fn run<S: Sampler + ?Sized>(self, sampler: &S) -> Self::Output;
}

/// Runs `job` with the concrete sampler behind `sampler` where it is a
/// [`crate::sampler::AnySampler`] (through [`crate::sampler::AnySampler::visit`]), else
/// with `sampler` itself — so that the pixel loop (and the path it traces) is compiled
/// once per concrete sampler and every draw is a direct, inlinable call: one match per
/// pixel instead of one per dimension drawn (issue #15's sampler dispatch). The one place
/// that dispatch happens, for the RGB pixel loop and the `aov` pass alike.
#[inline]
pub(crate) fn with_concrete_sampler<S: Sampler + ?Sized, J: SampledJob>(
    sampler: &S,
    job: J,
) -> J::Output {
    struct Visit<J>(J);
    impl<J: SampledJob> SamplerVisitor for Visit<J> {
        type Output = J::Output;
        #[inline]
        fn visit<S: Sampler>(self, sampler: &S) -> J::Output {
            self.0.run(sampler)
        }
    }
    match sampler.as_any_sampler() {
        Some(any) => any.visit(Visit(job)),
        None => job.run(sampler),
    }
}

/// The pixels of a rect, with the sampler's concrete type resolved and the camera's
/// constants computed once for the whole rect: the schedulers hand the kernel one film
/// row per pass, often one sample per pixel, so doing either per pixel (as
/// [`render_pixel_with_camera`] must) cost about as much as it did per sample (issue #15).
/// A single pixel is the 1 × 1 rect. Every traced ray is reported to `log` ([`capture`]).
struct RectSamples<'a, L> {
    scene: &'a Scene,
    camera: &'a Camera,
    rect: Rect,
    samples: Range<u32>,
    out: &'a mut [PixelAccum],
    stats: &'a mut KernelStats,
    log: &'a mut L,
}

impl<L: capture::RayLog> SampledJob for RectSamples<'_, L> {
    type Output = ();
    #[inline]
    fn run<S: Sampler + ?Sized>(self, sampler: &S) {
        let RectSamples {
            scene,
            camera,
            rect,
            samples,
            out,
            stats,
            log,
        } = self;
        let ray_gen = camera.ray_gen();
        let w = rect.width() as usize;
        for (row, y) in (rect.y0..rect.y1).enumerate() {
            for (col, x) in (rect.x0..rect.x1).enumerate() {
                sample_pixel(
                    scene,
                    sampler,
                    &ray_gen,
                    [x, y],
                    samples.clone(),
                    &mut out[row * w + col],
                    stats,
                    log,
                );
            }
        }
    }
}

/// Samples `samples` of `pixel` into `acc`: what every entry point of the kernel runs.
#[inline]
#[allow(clippy::too_many_arguments)]
fn sample_pixel<S: Sampler + ?Sized, L: capture::RayLog>(
    scene: &Scene,
    sampler: &S,
    ray_gen: &RayGen<'_>,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &mut PixelAccum,
    stats: &mut KernelStats,
    log: &mut L,
) {
    for index in samples {
        let key = SampleKey { pixel, index };
        let ray = camera_ray_from(scene, sampler, ray_gen, key);
        let l = radiance(scene, sampler, key, ray, stats, log);
        stats.samples += 1;
        if !l.is_finite() {
            stats.nonfinite += 1;
        }
        acc.add(l);
    }
}

/// The camera ray of sample `key`: the film position drawn from the reconstruction filter
/// (dimensions [`dims::FILM`]) and, for a camera with a lens, the lens position
/// ([`dims::LENS`]). Every integrator's pass starts here, so sample `i` of a pixel is the
/// same ray in all of them.
#[inline]
pub(crate) fn camera_ray<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    key: SampleKey,
) -> crate::math::Ray {
    camera_ray_from(scene, sampler, &camera.ray_gen(), key)
}

/// [`camera_ray`] from the camera's precomputed constants (the same ray, bit for bit).
#[inline]
pub(crate) fn camera_ray_from<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    ray_gen: &RayGen<'_>,
    key: SampleKey,
) -> crate::math::Ray {
    let camera = ray_gen.camera();
    let film = film_position(scene, sampler, ray_gen, key);
    let lens = if camera.has_lens() {
        sampler.sample_2d(key, dims::LENS)
    } else {
        [0.5; 2]
    };
    ray_gen.generate_ray(film, lens)
}

/// The film position of sample `key`'s camera ray: pixel plus the reconstruction filter's
/// sample of dimensions [`dims::FILM`] (the first half of [`camera_ray_from`]).
#[inline]
pub(crate) fn film_position<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    ray_gen: &RayGen<'_>,
    key: SampleKey,
) -> crate::math::Vec2 {
    let camera = ray_gen.camera();
    let u = sampler.sample_2d(key, dims::FILM);
    scene
        .film_sampler()
        .position(key.pixel, u, camera.width, camera.height)
}

/// The scene's integrator for one camera ray: the seam between the pixel loop and the
/// estimators. `path` and `direct` share the scene, sampler and dimension contract; `aov`
/// ([`aov`]) wraps one of them — its radiance is the nested integrator's (the scene's
/// `kind`), and its AOV channels come from a second pass over the same camera rays
/// ([`aov::render_aovs`]).
#[inline]
fn radiance<S: Sampler + ?Sized, L: capture::RayLog>(
    scene: &Scene,
    sampler: &S,
    key: SampleKey,
    ray: crate::math::Ray,
    stats: &mut KernelStats,
    log: &mut L,
) -> crate::math::Rgb {
    match scene.integrator().kind {
        IntegratorKind::Path => path::radiance(scene, sampler, key, ray, stats, log),
        IntegratorKind::Direct {
            emitter_samples,
            bsdf_samples,
        } => direct::radiance(
            scene,
            sampler,
            key,
            ray,
            emitter_samples,
            bsdf_samples,
            stats,
            log,
        ),
    }
}

/// [`render_rect`] through `camera` instead of the scene's own camera (see
/// [`render_pixel_with_camera`]).
pub fn render_rect_with_camera<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    rect: Rect,
    samples: Range<u32>,
    out: &mut [PixelAccum],
    stats: &mut KernelStats,
) {
    debug_assert_eq!(out.len() as u64, rect.area());
    if streams(scene, rect.area(), &samples) {
        return stream_rect(scene, sampler, camera, rect, samples, out, stats);
    }
    with_concrete_sampler(
        sampler,
        RectSamples {
            scene,
            camera,
            rect,
            samples,
            out,
            stats,
            log: &mut capture::NoLog,
        },
    );
}

/// [`render_rect_with_camera`] into film rows in place: row `i` of `rows` holds the pixels
/// of `rect`'s row `rect.y0 + i` (a scheduler's work unit, its rows slices of the film).
/// One kernel call for the whole unit, so the stream kernel fills its batches across rows:
/// called row by row, a 4 × 4 tile at 4 spp ran 16-path batches, each paying the batch's
/// set-up (then ≈ 140 KB of stack initialised), and cbox rendered 2.0× slower with 4 × 4
/// tiles than with 32 × 32 (`docs/accel.md`, stop 30).
pub fn render_rows_with_camera<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    rect: Rect,
    rows: &mut [&mut [PixelAccum]],
    samples: Range<u32>,
    stats: &mut KernelStats,
) {
    debug_assert_eq!(rows.len() as u32, rect.height());
    debug_assert!(rows.iter().all(|r| r.len() as u32 == rect.width()));
    if streams(scene, rect.area(), &samples) {
        let out = &mut stream::RowsSink::new(rows, rect.width());
        return stream_rect(scene, sampler, camera, rect, samples, out, stats);
    }
    for (y, row) in (rect.y0..rect.y1).zip(rows.iter_mut()) {
        let row_rect = Rect::new(rect.x0, y, rect.x1, y + 1);
        render_rect_with_camera(
            scene,
            sampler,
            camera,
            row_rect,
            samples.clone(),
            row,
            stats,
        );
    }
}

/// Fewest samples a call hands the stream kernel by default
/// ([`Scene::set_stream_min_samples`]); smaller calls run the scalar loop, which has no
/// per-call set-up (the two give the same bits, [`stream`]). Measured on 4 × 4 tiles (16
/// pixels a call, 256², one thread), scalar ÷ stream CPU time at 16 / 32 / 64 samples a
/// call: cbox 0.88 / 0.91 / 1.14, bunny_envmap 1.23 / 1.06 / 1.10.
pub const STREAM_MIN_SAMPLES: u64 = 64;

/// Whether a call of `area` pixels × `samples` runs the stream kernel: the `path`
/// integrator in stream mode, with at least [`Scene::stream_min_samples`] samples.
fn streams(scene: &Scene, area: u64, samples: &Range<u32>) -> bool {
    scene.kernel_mode() == KernelMode::Stream
        && scene.integrator().kind == IntegratorKind::Path
        && area * samples.len() as u64 >= scene.stream_min_samples()
}

/// The stream kernel over `rect`'s pixels, row-major, the `i`-th pixel's samples into
/// slot `i` of `out`.
#[allow(clippy::too_many_arguments)]
fn stream_rect<S: Sampler + ?Sized, O: stream::SampleSink + ?Sized>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    rect: Rect,
    samples: Range<u32>,
    out: &mut O,
    stats: &mut KernelStats,
) {
    let pixels = (rect.y0..rect.y1).flat_map(move |y| (rect.x0..rect.x1).map(move |x| [x, y]));
    with_concrete_sampler(
        sampler,
        StreamJob {
            scene,
            camera,
            pixels,
            samples,
            out,
            stats,
        },
    );
}

/// [`RectSamples`] for the stream form of the `path` integrator ([`stream`]): samples of
/// `pixels`, the `i`-th pixel's into slot `i` of `out`.
struct StreamJob<'a, P, O: ?Sized> {
    scene: &'a Scene,
    camera: &'a Camera,
    pixels: P,
    samples: Range<u32>,
    out: &'a mut O,
    stats: &'a mut KernelStats,
}

impl<P: Iterator<Item = [u32; 2]>, O: stream::SampleSink + ?Sized> SampledJob
    for StreamJob<'_, P, O>
{
    type Output = ();
    fn run<S: Sampler + ?Sized>(self, sampler: &S) {
        let ray_gen = self.camera.ray_gen();
        stream::render_pixels(
            self.scene,
            sampler,
            &ray_gen,
            self.pixels,
            self.samples,
            self.out,
            self.stats,
        );
    }
}

/// How the `path` integrator's samples are traced — never what they are: both give the
/// same bits (see [`stream`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelMode {
    /// One path at a time, start to end ([`path`]).
    Scalar,
    /// A batch of paths a bounce at a time, its rays traced together ([`stream`]): the
    /// default, faster on every scene measured (`docs/accel.md`, issue #15).
    #[default]
    Stream,
}

impl KernelMode {
    pub fn name(self) -> &'static str {
        match self {
            KernelMode::Scalar => "scalar",
            KernelMode::Stream => "stream",
        }
    }
}

impl std::fmt::Display for KernelMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for KernelMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "scalar" => Ok(KernelMode::Scalar),
            "stream" => Ok(KernelMode::Stream),
            _ => Err(format!(
                "unknown kernel `{s}`: expected `scalar` or `stream`"
            )),
        }
    }
}
