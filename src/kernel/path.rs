//! Unidirectional path tracing with next-event estimation and MIS, matching Mitsuba 3's
//! `path` integrator (`src/integrators/path.cpp`) term for term:
//!
//! * depth counting: emission is collected at every vertex, and the path continues only
//!   while `depth + 1 < max_depth` (−1 = unbounded), so `max_depth = 1` shows emitters only
//!   and `2` is direct lighting;
//! * emitter sampling only at BSDFs with a smooth lobe, lights chosen uniformly, weighted
//!   against BSDF sampling with the power heuristic; delta lights and delta BSDF lobes get
//!   no MIS;
//! * Russian roulette from `depth >= rr_depth`, continuing with probability
//!   `min(max(throughput) · η², 0.95)`;
//! * `hide_emitters` hides emitters seen directly by the camera.

use super::KernelStats;
use super::capture::RayLog;
use super::dims;
use crate::emitter::{Emitter, EmitterSample};
use crate::math::{Ray, Rgb, Vec3, mis_power};
use crate::sampler::{SampleKey, Sampler};
use crate::scene::{Scene, SurfaceHit};

/// Radiance arriving along a camera ray.
#[inline]
pub fn radiance<S: Sampler + ?Sized, L: RayLog>(
    scene: &Scene,
    sampler: &S,
    key: SampleKey,
    ray: Ray,
    stats: &mut KernelStats,
    log: &mut L,
) -> Rgb {
    // One branch per camera ray; the path loop is compiled once per setting, so the
    // production loop carries no test switch.
    if scene.integrator().disable_mis {
        trace::<S, L, false>(scene, sampler, key, ray, stats, log)
    } else {
        trace::<S, L, true>(scene, sampler, key, ray, stats, log)
    }
}

/// The path loop; `MIS = false` is the test-only kernel that weighs both strategies 1.
/// One path start to end: each vertex's statements are [`vertex`]'s (the stream kernel,
/// [`super::stream`], runs the same function a bounce at a time over a batch), the shadow
/// ray is traced as soon as the vertex asks for it.
#[inline]
fn trace<S: Sampler + ?Sized, L: RayLog, const MIS: bool>(
    scene: &Scene,
    sampler: &S,
    key: SampleKey,
    mut ray: Ray,
    stats: &mut KernelStats,
    log: &mut L,
) -> Rgb {
    let mut p = PathState::new(key, 0, &ray);
    let mut shadow = super::stream::NO_RAY;
    loop {
        stats.rays += 1;
        let hit = scene.intersect(&ray);
        log.closest(scene, &ray, hit.is_some());
        let (next, value) = vertex::<S, _, MIS>(
            scene,
            sampler,
            &mut p,
            &ray,
            hit.as_ref(),
            &mut shadow,
            &mut AtOnce,
        );
        if let Some(v) = value {
            stats.shadow_rays += 1;
            let occluded = scene.occluded(&shadow);
            log.shadow(scene, &shadow, occluded);
            if !occluded {
                p.result += v;
            }
        }
        match next {
            Some(r) => ray = r,
            None => {
                log.skipped_shadows(p.skipped_shadows);
                return p.radiance();
            }
        }
    }
}

/// One path's state between bounces: what the scalar loop keeps in locals.
#[derive(Clone, Copy)]
pub(super) struct PathState {
    pub(super) key: SampleKey,
    /// Film accumulator (index into the rect's `out`; the stream kernel's).
    pub(super) slot: u32,
    pub(super) result: Rgb,
    throughput: Rgb,
    eta: f32,
    depth: u32,
    /// The previous vertex: position, BSDF pdf of the direction taken, and whether the
    /// lobe was a delta. The camera acts as a delta "BSDF" (no MIS on the first hit).
    prev_p: Vec3,
    prev_pdf: f32,
    prev_delta: bool,
    /// A non-finite throughput: the sample is reported as NaN (and dropped by the film).
    nonfinite: bool,
    /// Emitter samples of this path with a nonzero pdf whose BSDF value was zero, so that
    /// no shadow ray was traced ([`RayLog::skipped_shadows`]).
    pub(super) skipped_shadows: u32,
}

impl PathState {
    /// A path leaving the camera along `ray`.
    pub(super) fn new(key: SampleKey, slot: u32, ray: &Ray) -> PathState {
        PathState {
            key,
            slot,
            result: Rgb::ZERO,
            throughput: Rgb::ONE,
            eta: 1.0,
            depth: 0,
            prev_p: ray.o,
            prev_pdf: 1.0,
            prev_delta: true,
            nonfinite: false,
            skipped_shadows: 0,
        }
    }

    /// The path's radiance once it has ended.
    pub(super) fn radiance(&self) -> Rgb {
        if self.nonfinite {
            Rgb::splat(f32::NAN)
        } else {
            self.result
        }
    }
}

/// Where [`vertex`] gets its two emitter lookups, the next-event sample at a surface and
/// the environment's radiance and pdf along an escaped ray: the scalar loop computes them
/// as it goes ([`AtOnce`]); the stream kernel computes a bounce's in batches beforehand
/// (table lookups whose cache misses then overlap across paths) and hands each path its
/// own. Both are pure functions of the path's state, so where they are computed cannot
/// change a bit.
pub(super) trait EmitterQueries {
    /// The emitter sample [`light_query`] asks for at `si` (`None`: no query, or the
    /// emitter's sample is empty).
    fn light<S: Sampler + ?Sized>(
        &mut self,
        scene: &Scene,
        sampler: &S,
        p: &PathState,
        si: &SurfaceHit,
    ) -> Option<EmitterSample>;
    /// The environment's radiance along `d` and, with `pdf`, its solid-angle pdf
    /// (`Emitter::eval_pdf_environment`; without `pdf`, the pdf is not read).
    fn environment(&mut self, env: &Emitter, d: Vec3, pdf: bool) -> (Rgb, f32);
}

/// The scalar loop's [`EmitterQueries`]: each lookup when the vertex asks.
pub(super) struct AtOnce;

impl EmitterQueries for AtOnce {
    #[inline(always)]
    fn light<S: Sampler + ?Sized>(
        &mut self,
        scene: &Scene,
        sampler: &S,
        p: &PathState,
        si: &SurfaceHit,
    ) -> Option<EmitterSample> {
        let (li, u) = light_query(scene, sampler, p, si)?;
        scene.emitters()[li as usize].sample_direction(si.p, u)
    }
    #[inline(always)]
    fn environment(&mut self, env: &Emitter, d: Vec3, pdf: bool) -> (Rgb, f32) {
        if pdf {
            env.eval_pdf_environment(d)
        } else {
            (env.eval_environment(d), 0.0)
        }
    }
}

/// The emitter and variates of path `p`'s next-event estimation at `si`, or `None` where the
/// vertex samples no emitter: the path ends here by depth, there are no emitters, or the
/// BSDF has no smooth lobe (Mitsuba's `path.cpp`). Lights are chosen uniformly.
#[inline(always)]
pub(super) fn light_query<S: Sampler + ?Sized>(
    scene: &Scene,
    sampler: &S,
    p: &PathState,
    si: &SurfaceHit,
) -> Option<(u32, [f32; 2])> {
    let max_depth = scene.integrator().max_depth;
    let n_lights = scene.emitters().len() as u32;
    if (max_depth >= 0 && p.depth as i64 + 1 >= max_depth as i64)
        || n_lights == 0
        || !scene.bsdf_has_smooth(si.bsdf)
    {
        return None;
    }
    let base = dims::bounce_base(p.depth);
    let li = if n_lights == 1 {
        0
    } else {
        let u_sel = sampler.sample_1d(p.key, base + dims::LIGHT_SELECT);
        ((u_sel * n_lights as f32) as u32).min(n_lights - 1)
    };
    Some((li, sampler.sample_2d(p.key, base + dims::LIGHT_2D)))
}

/// One vertex of the path loop for path `p`, whose ray `ray` found `si`: adds
/// the emission seen, writes the emitter-sampled shadow ray into `shadow` and returns the
/// radiance it carries if unoccluded (`None`: no shadow ray), and returns the next ray
/// (`None`: the path ends). Both kernels run it: [`trace`] traces the shadow ray at once,
/// [`super::stream`] with the batch's other shadow rays.
#[inline(always)]
pub(super) fn vertex<S: Sampler + ?Sized, Q: EmitterQueries, const MIS: bool>(
    scene: &Scene,
    sampler: &S,
    p: &mut PathState,
    ray: &Ray,
    si: Option<&SurfaceHit>,
    shadow: &mut Ray,
    queries: &mut Q,
) -> (Option<Ray>, Option<Rgb>) {
    let integ = scene.integrator();
    let emitters = scene.emitters();
    let sel_pdf = scene.light_selection_pdf();
    let key = p.key;
    let visible_emitter = !(p.depth == 0 && integ.hide_emitters);

    let Some(si) = si else {
        if let (true, Some((_, env))) = (visible_emitter, scene.environment()) {
            let (le, w) = if p.prev_delta || !MIS {
                (queries.environment(env, ray.d, false).0, 1.0)
            } else {
                let (le, pdf) = queries.environment(env, ray.d, true);
                (le, mis_power(p.prev_pdf, pdf * sel_pdf))
            };
            p.result += p.throughput * le * w;
        }
        return (None, None);
    };

    if let (true, Some(ei)) = (visible_emitter, si.emitter) {
        let e = &emitters[ei as usize];
        let le = e.eval_surface(si.frame.n, -ray.d);
        if le != Rgb::ZERO {
            let w = if p.prev_delta || !MIS {
                1.0
            } else {
                let em_pdf = e.pdf_surface(p.prev_p, si.p, si.frame.n, ray.d, si.t) * sel_pdf;
                mis_power(p.prev_pdf, em_pdf)
            };
            p.result += p.throughput * le * w;
        }
    }

    if integ.max_depth >= 0 && p.depth as i64 + 1 >= integ.max_depth as i64 {
        return (None, None);
    }

    let bsdf = scene.bsdf(si.bsdf);
    let sp = si.shading_point();
    let wi = si.frame.to_local(-ray.d);
    let base = dims::bounce_base(p.depth);

    // Emitter sampling: as the scalar loop, with the shadow ray handed back instead of
    // traced here.
    let mut value = None;
    if let Some(es) = queries.light(scene, sampler, p, si)
        && es.pdf > 0.0
        && es.weight != Rgb::ZERO
    {
        let wo = si.frame.to_local(es.d);
        let (f, bsdf_pdf) = bsdf.eval_pdf(sp, wi, wo);
        if f == Rgb::ZERO {
            p.skipped_shadows += 1;
        } else {
            *shadow = si.spawn_shadow_ray(es.d, es.dist);
            let w = if es.delta || !MIS {
                1.0
            } else {
                mis_power(es.pdf * sel_pdf, bsdf_pdf)
            };
            value = Some(p.throughput * f * es.weight * (w / sel_pdf));
        }
    }

    // BSDF sampling.
    let u_lobe = if bsdf.reads_lobe_variate() {
        sampler.sample_1d(key, base + dims::BSDF_LOBE)
    } else {
        0.0
    };
    let u_dir = sampler.sample_2d(key, base + dims::BSDF_2D);
    let Some(bs) = bsdf.sample(sp, wi, u_lobe, u_dir) else {
        return (None, value);
    };
    let d: Vec3 = si.frame.to_world(bs.wo);
    p.throughput *= bs.weight;
    p.eta *= bs.eta;
    p.prev_p = si.p;
    p.prev_pdf = bs.pdf;
    p.prev_delta = bs.delta;
    let next = si.spawn_ray(d);
    p.depth += 1;

    // Russian roulette.
    let t_max = p.throughput.max_element();
    if integ.rr_depth >= 0 && p.depth as i64 >= integ.rr_depth as i64 {
        let q = (t_max * p.eta * p.eta).min(0.95);
        if sampler.sample_1d(key, base + dims::ROULETTE) >= q {
            return (None, value);
        }
        p.throughput /= q;
    }
    if !t_max.is_finite() {
        p.nonfinite = true;
        return (None, value);
    }
    if t_max <= 0.0 {
        return (None, value);
    }
    (Some(next), value)
}
