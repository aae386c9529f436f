//! The one path-tracing kernel every sampler and scheduler feeds.
//!
//! The kernel knows nothing about threads: a scheduler calls [`render_rect`] (or
//! [`render_pixel`]) for disjoint pixel sets and sample ranges. Each pixel adds its samples
//! one at a time in index order into its own accumulator, so the result depends only on the
//! job, never on who rendered what when.

pub mod capture;
pub mod dims;
pub mod direct;
pub mod path;

use crate::film::{PixelAccum, Rect};
use crate::sampler::{SampleKey, Sampler, SamplerVisitor};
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
    match sampler.as_any_sampler() {
        Some(any) => any.visit(PixelSamples {
            scene,
            camera,
            pixel,
            samples,
            acc,
            stats,
            log,
        }),
        None => render_samples(scene, sampler, camera, pixel, samples, acc, stats, log),
    }
}

/// One pixel's sample loop waiting for its sampler type: [`render_pixel_logged`] hands it
/// to [`crate::sampler::AnySampler::visit`], so that the loop (and the path it traces) is
/// compiled once per concrete sampler and every draw is a direct, inlinable call — one
/// match per pixel instead of one per dimension drawn (issue #15's sampler dispatch).
struct PixelSamples<'a, L> {
    scene: &'a Scene,
    camera: &'a Camera,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &'a mut PixelAccum,
    stats: &'a mut KernelStats,
    log: &'a mut L,
}

impl<L: capture::RayLog> SamplerVisitor for PixelSamples<'_, L> {
    type Output = ();
    #[inline]
    fn visit<S: Sampler>(self, sampler: &S) {
        render_samples(
            self.scene,
            sampler,
            self.camera,
            self.pixel,
            self.samples,
            self.acc,
            self.stats,
            self.log,
        );
    }
}

/// Samples `samples` of `pixel`, in index order, into `acc`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn render_samples<S: Sampler + ?Sized, L: capture::RayLog>(
    scene: &Scene,
    sampler: &S,
    camera: &Camera,
    pixel: [u32; 2],
    samples: Range<u32>,
    acc: &mut PixelAccum,
    stats: &mut KernelStats,
    log: &mut L,
) {
    let film_sampler = scene.film_sampler();
    for index in samples {
        let key = SampleKey { pixel, index };
        let u = sampler.sample_2d(key, dims::FILM);
        let film = film_sampler.position(pixel, u, camera.width, camera.height);
        let lens = if camera.has_lens() {
            sampler.sample_2d(key, dims::LENS)
        } else {
            [0.5; 2]
        };
        let ray = camera.generate_ray(film, lens);
        let l = radiance(scene, sampler, key, ray, stats, log);
        stats.samples += 1;
        if !l.is_finite() {
            stats.nonfinite += 1;
        }
        acc.add(l);
    }
}

/// The scene's integrator for one camera ray (the seam between the pixel loop and the
/// estimators: `path` and `direct` share the scene, sampler and dimension contract).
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
    let w = rect.width() as usize;
    for (row, y) in (rect.y0..rect.y1).enumerate() {
        for (col, x) in (rect.x0..rect.x1).enumerate() {
            render_pixel_with_camera(
                scene,
                sampler,
                camera,
                [x, y],
                samples.clone(),
                &mut out[row * w + col],
                stats,
            );
        }
    }
}
