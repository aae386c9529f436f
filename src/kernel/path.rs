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
use crate::math::{Ray, Rgb, Vec3, mis_power};
use crate::sampler::{SampleKey, Sampler};
use crate::scene::Scene;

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
#[inline]
fn trace<S: Sampler + ?Sized, L: RayLog, const MIS: bool>(
    scene: &Scene,
    sampler: &S,
    key: SampleKey,
    mut ray: Ray,
    stats: &mut KernelStats,
    log: &mut L,
) -> Rgb {
    let integ = scene.integrator();
    let emitters = scene.emitters();
    let n_lights = emitters.len() as u32;
    let sel_pdf = if n_lights > 0 {
        1.0 / n_lights as f32
    } else {
        0.0
    };

    let mut result = Rgb::ZERO;
    let mut throughput = Rgb::ONE;
    let mut eta = 1.0f32;
    let mut depth: u32 = 0;
    // The previous vertex: position, BSDF pdf of the direction taken, and whether the lobe
    // was a delta. The camera acts as a delta "BSDF" (no MIS on the first hit).
    let mut prev_p = ray.o;
    let mut prev_pdf = 1.0f32;
    let mut prev_delta = true;

    loop {
        stats.rays += 1;
        let hit = scene.intersect(&ray);
        log.closest(scene, &ray, hit.is_some());
        let visible_emitter = !(depth == 0 && integ.hide_emitters);

        // Borrowed, not moved out of the `Option`: the hit record is large.
        let Some(si) = hit.as_ref() else {
            if let (true, Some((_, env))) = (visible_emitter, scene.environment()) {
                let (le, w) = if prev_delta || !MIS {
                    (env.eval_environment(ray.d), 1.0)
                } else {
                    let (le, pdf) = env.eval_pdf_environment(ray.d);
                    (le, mis_power(prev_pdf, pdf * sel_pdf))
                };
                result += throughput * le * w;
            }
            break;
        };

        if let (true, Some(ei)) = (visible_emitter, si.emitter) {
            let e = &emitters[ei as usize];
            let le = e.eval_surface(si.frame.n, -ray.d);
            if le != Rgb::ZERO {
                let w = if prev_delta || !MIS {
                    1.0
                } else {
                    let em_pdf = e.pdf_surface(prev_p, si.p, si.frame.n, ray.d, si.t) * sel_pdf;
                    mis_power(prev_pdf, em_pdf)
                };
                result += throughput * le * w;
            }
        }

        if integ.max_depth >= 0 && depth as i64 + 1 >= integ.max_depth as i64 {
            break;
        }

        let bsdf = scene.bsdf(si.bsdf);
        let sp = si.shading_point();
        let wi = si.frame.to_local(-ray.d);
        let base = dims::bounce_base(depth);

        // Emitter sampling.
        if n_lights > 0 && scene.bsdf_has_smooth(si.bsdf) {
            // One light needs no choice: its selection dimension is left undrawn (a
            // sampler is a pure function of (pixel, index, dim), so no other number moves).
            let li = if n_lights == 1 {
                0
            } else {
                let u_sel = sampler.sample_1d(key, base + dims::LIGHT_SELECT);
                ((u_sel * n_lights as f32) as u32).min(n_lights - 1)
            };
            let u_light = sampler.sample_2d(key, base + dims::LIGHT_2D);
            if let Some(es) = emitters[li as usize].sample_direction(si.p, u_light)
                && es.pdf > 0.0
                && es.weight != Rgb::ZERO
            {
                let wo = si.frame.to_local(es.d);
                let (f, bsdf_pdf) = bsdf.eval_pdf(sp, wi, wo);
                if f != Rgb::ZERO {
                    stats.shadow_rays += 1;
                    let shadow = si.spawn_shadow_ray(es.d, es.dist);
                    let occluded = scene.occluded(&shadow);
                    log.shadow(scene, &shadow, occluded);
                    if !occluded {
                        let w = if es.delta || !MIS {
                            1.0
                        } else {
                            mis_power(es.pdf * sel_pdf, bsdf_pdf)
                        };
                        result += throughput * f * es.weight * (w / sel_pdf);
                    }
                }
            }
        }

        // BSDF sampling.
        // Drawn only for BSDFs that read it (not `diffuse`), as the light selection above.
        let u_lobe = if bsdf.reads_lobe_variate() {
            sampler.sample_1d(key, base + dims::BSDF_LOBE)
        } else {
            0.0
        };
        let u_dir = sampler.sample_2d(key, base + dims::BSDF_2D);
        let Some(bs) = bsdf.sample(sp, wi, u_lobe, u_dir) else {
            break;
        };
        let d: Vec3 = si.frame.to_world(bs.wo);
        throughput *= bs.weight;
        eta *= bs.eta;
        prev_p = si.p;
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        ray = si.spawn_ray(d);
        depth += 1;

        // Russian roulette.
        let t_max = throughput.max_element();
        if integ.rr_depth >= 0 && depth as i64 >= integ.rr_depth as i64 {
            let q = (t_max * eta * eta).min(0.95);
            if sampler.sample_1d(key, base + dims::ROULETTE) >= q {
                break;
            }
            throughput /= q;
        }
        if !t_max.is_finite() {
            // Reported as a non-finite sample and dropped by the film.
            return Rgb::splat(f32::NAN);
        }
        if t_max <= 0.0 {
            break;
        }
    }
    result
}
