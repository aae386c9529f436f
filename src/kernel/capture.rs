//! Ray capture: the kernel's rays, recorded as it traces them, so that exactly those rays
//! can be traced again by the BVH alone (`experiments/rays.rs`, issue #9's "in-render ray
//! throughput ≥ 70 % of obvhs' raw traversal rate on the same scene's rays").
//!
//! The path loop is generic over a [`RayLog`]; normal rendering uses [`NoLog`], whose
//! empty inlined methods compile away: images are bit-identical to the kernel before the
//! hook existed, and its render CPU time side by side within noise (docs/experiments.md, "Rays"). The
//! capturing kernel is a separate monomorphisation reached only through
//! [`render_rect_captured`].

use super::{KernelStats, render_pixel_logged};
use crate::accel::TraversalRay;
use crate::film::{PixelAccum, Rect};
use crate::math::Ray;
use crate::sampler::Sampler;
use crate::scene::Scene;
use std::ops::Range;

/// Observer of every ray the kernel traces, with its outcome.
pub trait RayLog {
    /// A closest-hit ray and whether it hit anything.
    fn closest(&mut self, scene: &Scene, ray: &Ray, hit: bool);
    /// A shadow ray and whether it was occluded.
    fn shadow(&mut self, scene: &Scene, ray: &Ray, occluded: bool);
    /// At a path's end: `n` of its emitter samples had a nonzero pdf but a zero BSDF
    /// value (the light below a one-sided surface, say), so no shadow ray was traced for
    /// them. Mitsuba 3's `path` traces one for each (`Scene::sample_emitter_direction`
    /// tests visibility before the integrator evaluates the BSDF): the same estimator
    /// there traces `shadow + n` shadow rays, which is what a per-ray comparison with it
    /// needs (`experiments/rays.rs`).
    fn skipped_shadows(&mut self, n: u32);
}

/// The production kernel's log: records nothing.
pub struct NoLog;

impl RayLog for NoLog {
    #[inline(always)]
    fn closest(&mut self, _: &Scene, _: &Ray, _: bool) {}
    #[inline(always)]
    fn shadow(&mut self, _: &Scene, _: &Ray, _: bool) {}
    #[inline(always)]
    fn skipped_shadows(&mut self, _: u32) {}
}

/// A recorded ray in the form the BVH traverses it, its kind and its in-render outcome.
#[derive(Clone, Copy, Debug)]
pub struct CapturedRay {
    pub ray: TraversalRay,
    /// Shadow (occlusion) ray rather than closest hit.
    pub shadow: bool,
    /// In the render: a closest-hit ray hit, or a shadow ray was occluded.
    pub hit: bool,
}

/// The first `limit` rays of a render, in the order the kernel traced them; rays beyond
/// the limit are counted, not stored.
pub struct RayCapture {
    pub rays: Vec<CapturedRay>,
    limit: usize,
    /// Rays seen past the limit.
    pub dropped: u64,
    /// Shadow rays not traced because the BSDF's value was zero ([`RayLog::skipped_shadows`]),
    /// over the whole render (not limited).
    pub skipped_shadows: u64,
}

impl RayCapture {
    pub fn new(limit: usize) -> RayCapture {
        RayCapture {
            rays: Vec::with_capacity(limit.min(1 << 22)),
            limit,
            dropped: 0,
            skipped_shadows: 0,
        }
    }

    fn push(&mut self, scene: &Scene, ray: &Ray, shadow: bool, hit: bool) {
        if self.rays.len() < self.limit {
            self.rays.push(CapturedRay {
                ray: scene.traversal_ray(ray),
                shadow,
                hit,
            });
        } else {
            self.dropped += 1;
        }
    }
}

impl RayLog for RayCapture {
    fn closest(&mut self, scene: &Scene, ray: &Ray, hit: bool) {
        self.push(scene, ray, false, hit);
    }
    fn shadow(&mut self, scene: &Scene, ray: &Ray, occluded: bool) {
        self.push(scene, ray, true, occluded);
    }
    fn skipped_shadows(&mut self, n: u32) {
        self.skipped_shadows += n as u64;
    }
}

/// [`super::render_rect`] with every traced ray reported to `log`; the image and the
/// statistics are bit-identical to the normal kernel's.
pub fn render_rect_captured<S: Sampler + ?Sized, L: RayLog>(
    scene: &Scene,
    sampler: &S,
    rect: Rect,
    samples: Range<u32>,
    out: &mut [PixelAccum],
    stats: &mut KernelStats,
    log: &mut L,
) {
    debug_assert_eq!(out.len() as u64, rect.area());
    let w = rect.width() as usize;
    for (row, y) in (rect.y0..rect.y1).enumerate() {
        for (col, x) in (rect.x0..rect.x1).enumerate() {
            render_pixel_logged(
                scene,
                sampler,
                scene.camera(),
                [x, y],
                samples.clone(),
                &mut out[row * w + col],
                stats,
                log,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{KernelStats, render_rect};
    use crate::sampler::{SamplerConfig, build};
    use crate::scene::load;

    fn cornell(res: u32) -> Scene {
        let xml = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data/scenes/cornell-box/scene.xml");
        let defines = [("res".to_string(), res.to_string())];
        Scene::build(load(&xml, &defines).expect("cornell-box loads")).expect("builds")
    }

    /// The capturing kernel renders the same image and counts the same rays as the normal
    /// one, records every ray it counts, and obvhs alone (`closest_raw` / `occluded_raw`)
    /// reproduces each recorded outcome: the retrace in `experiments/rays.rs` traces
    /// exactly the render's rays.
    #[test]
    fn capture_is_exact_and_retraces_identically() {
        let scene = cornell(12);
        let sampler = build(&SamplerConfig::named("independent")).unwrap();
        let rect = Rect::new(0, 0, 12, 12);
        let mut a = vec![PixelAccum::default(); rect.area() as usize];
        let mut b = a.clone();
        let (mut sa, mut sb) = (KernelStats::default(), KernelStats::default());
        render_rect(&scene, &sampler, rect, 0..3, &mut a, &mut sa);
        let mut cap = RayCapture::new(usize::MAX);
        render_rect_captured(&scene, &sampler, rect, 0..3, &mut b, &mut sb, &mut cap);
        assert_eq!(sa, sb);
        assert!(a.iter().zip(&b).all(|(x, y)| x == y), "images differ");
        assert_eq!(cap.rays.len() as u64, sa.total_rays());
        assert_eq!(
            cap.rays.iter().filter(|r| r.shadow).count() as u64,
            sa.shadow_rays
        );
        assert_eq!(cap.dropped, 0);
        let accel = scene.accel();
        for r in &cap.rays {
            let hit = if r.shadow {
                accel.occluded_raw(&r.ray)
            } else {
                accel.closest_raw(&r.ray).is_some()
            };
            assert_eq!(hit, r.hit, "{r:?}");
        }
        // Both kinds and both outcomes occur, so the check above is not vacuous.
        assert!(cap.rays.iter().any(|r| r.shadow && r.hit));
        assert!(cap.rays.iter().any(|r| r.shadow && !r.hit));
        assert!(cap.rays.iter().any(|r| !r.shadow && r.hit));
        assert!(cap.rays.iter().any(|r| !r.shadow && !r.hit));
    }

    /// A one-sided diffuse floor seen from above, lit by a point light at `light_z`.
    fn floor_lit_from(light_z: f32) -> Scene {
        let xml = format!(
            r#"<scene version="3.0.0">
                 <integrator type="path"><integer name="max_depth" value="4"/></integrator>
                 <sensor type="perspective">
                   <float name="fov" value="60"/>
                   <transform name="to_world">
                     <lookat origin="0, 0, 2" target="0, 0, 0" up="0, 1, 0"/>
                   </transform>
                   <film type="hdrfilm">
                     <integer name="width" value="8"/><integer name="height" value="8"/>
                   </film>
                 </sensor>
                 <shape type="rectangle"><bsdf type="diffuse"/></shape>
                 <emitter type="point">
                   <point name="position" x="0.1" y="0.2" z="{light_z}"/>
                   <rgb name="intensity" value="1"/>
                 </emitter>
               </scene>"#
        );
        Scene::build(crate::scene::load_str(&xml, std::path::Path::new("."), &[]).unwrap()).unwrap()
    }

    /// Property: an emitter sample whose BSDF value is zero is counted as a skipped shadow
    /// ray, and only such a sample. Lit from below, every floor hit's light sample lies
    /// under the one-sided diffuse floor: no shadow ray is traced and each first hit counts
    /// one skip (the bounce leaves upwards and escapes, so there is no second hit). Lit
    /// from above, each first hit traces its shadow ray and nothing is skipped.
    #[test]
    fn skipped_shadows_count_zero_bsdf_light_samples() {
        let sampler = build(&SamplerConfig::named("independent")).unwrap();
        let rect = Rect::new(0, 0, 8, 8);
        for (light_z, below) in [(-1.0, true), (1.0, false)] {
            let scene = floor_lit_from(light_z);
            let mut film = vec![PixelAccum::default(); rect.area() as usize];
            let mut stats = KernelStats::default();
            let mut cap = RayCapture::new(usize::MAX);
            render_rect_captured(
                &scene,
                &sampler,
                rect,
                0..4,
                &mut film,
                &mut stats,
                &mut cap,
            );
            let hits = cap.rays.iter().filter(|r| !r.shadow && r.hit).count() as u64;
            assert!(hits > 100, "the camera sees the floor: {hits} hits");
            if below {
                assert_eq!((stats.shadow_rays, cap.skipped_shadows), (0, hits));
            } else {
                assert_eq!((stats.shadow_rays, cap.skipped_shadows), (hits, 0));
            }
        }
    }

    /// Past its limit the capture stores nothing more and counts what it drops.
    #[test]
    fn capture_limit_counts_dropped_rays() {
        let scene = cornell(8);
        let sampler = build(&SamplerConfig::named("independent")).unwrap();
        let rect = Rect::new(0, 0, 8, 8);
        let mut film = vec![PixelAccum::default(); rect.area() as usize];
        let mut stats = KernelStats::default();
        let mut cap = RayCapture::new(100);
        render_rect_captured(
            &scene,
            &sampler,
            rect,
            0..2,
            &mut film,
            &mut stats,
            &mut cap,
        );
        assert_eq!(cap.rays.len(), 100);
        assert_eq!(cap.dropped, stats.total_rays() - 100);
    }
}
