//! Mitsuba 3's `direct` integrator (`src/integrators/direct.cpp`): direct illumination
//! only — emission seen by the camera plus one bounce of light from the emitters — with
//! `emitter_samples` (E) emitter-sampled and `bsdf_samples` (B) BSDF-sampled directions per
//! camera ray. The two techniques are combined with Veach's multi-sample MIS (Veach 1997,
//! §9.2.2, power heuristic with the sample counts as the fractions `E/(E+B)` and
//! `B/(E+B)`), each technique's sum averaged over its own count, exactly as Mitsuba:
//!
//! ```text
//! L = Le(camera hit)                                   (unless hide_emitters)
//!   + 1/E Σ_e  w(p_e·E/(E+B), p_b·B/(E+B)) · f · Le/p_e  (only at BSDFs with a smooth lobe)
//!   + 1/B Σ_b  w(p_b·B/(E+B), p_e·E/(E+B)) · f/p_b · Le  (BSDF samples that hit an emitter)
//! ```
//!
//! with `w(a, b) = a² / (a² + b²)`; delta lights take weight 1 (and `1/E`'s factor is
//! dropped for them, as Mitsuba does), delta BSDF lobes see an emitter pdf of 0. With
//! `E = 0` or `B = 0` the other technique alone is unbiased; E = B = 1 is the `path`
//! integrator's direct-lighting estimate. This is "the classic MIS experiment": sweep E
//! and B over one scene (Veach's glossy plates) to see each technique fail where the other
//! succeeds.
//!
//! Dimensions (see [`super::dims`]): after film and lens, emitter sample `i` uses
//! `4 + 3i` (light selection) and `4 + 3i + 1, 2` (position on the light); BSDF sample `j`
//! uses `4 + 3E + 3j` (lobe) and `+ 1, 2` (direction) — fixed per (E, B), so a sample's
//! numbers depend only on (pixel, index, dimension, seed).

use super::KernelStats;
use super::capture::RayLog;
use super::dims;
use crate::math::{Ray, Rgb, mis_power};
use crate::sampler::{SampleKey, Sampler};
use crate::scene::Scene;

/// Radiance arriving along a camera ray, by Mitsuba's `direct` estimator.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn radiance<S: Sampler + ?Sized, L: RayLog>(
    scene: &Scene,
    sampler: &S,
    key: SampleKey,
    ray: Ray,
    emitter_samples: u32,
    bsdf_samples: u32,
    stats: &mut KernelStats,
    log: &mut L,
) -> Rgb {
    let integ = scene.integrator();
    let emitters = scene.emitters();
    let n_lights = emitters.len() as u32;
    let sel_pdf = scene.light_selection_pdf();
    let sum = (emitter_samples + bsdf_samples) as f32;
    let frac_lum = emitter_samples as f32 / sum;
    let frac_bsdf = bsdf_samples as f32 / sum;
    let weight_lum = 1.0 / emitter_samples as f32;
    let weight_bsdf = 1.0 / bsdf_samples as f32;

    let mut result = Rgb::ZERO;
    stats.rays += 1;
    let hit = scene.intersect(&ray);
    log.closest(scene, &ray, hit.is_some());
    let Some(si) = hit else {
        if let (false, Some((_, env))) = (integ.hide_emitters, scene.environment()) {
            result += env.eval_environment(ray.d);
        }
        return result;
    };
    if let (false, Some(ei)) = (integ.hide_emitters, si.emitter) {
        result += emitters[ei as usize].eval_surface(si.frame.n, -ray.d);
    }

    let bsdf = scene.bsdf(si.bsdf);
    let sp = si.shading_point();
    let wi = si.frame.to_local(-ray.d);

    // Emitter sampling (only where the BSDF has a smooth lobe, Mitsuba's `Smooth` flag).
    if n_lights > 0 && scene.bsdf_has_smooth(si.bsdf) {
        for i in 0..emitter_samples {
            let base = dims::direct_emitter_base(i);
            let u_sel = sampler.sample_1d(key, base + dims::DIRECT_SELECT);
            let u_light = sampler.sample_2d(key, base + dims::DIRECT_LIGHT_2D);
            let li = ((u_sel * n_lights as f32) as u32).min(n_lights - 1);
            let Some(es) = emitters[li as usize].sample_direction(si.p, u_light) else {
                continue;
            };
            let positive = es.pdf > 0.0;
            if !positive || es.weight == Rgb::ZERO {
                continue;
            }
            let wo = si.frame.to_local(es.d);
            let (f, bsdf_pdf) = bsdf.eval_pdf(sp, wi, wo);
            if f == Rgb::ZERO {
                continue;
            }
            stats.shadow_rays += 1;
            let shadow = si.spawn_shadow_ray(es.d, es.dist);
            let occluded = scene.occluded(&shadow);
            log.shadow(scene, &shadow, occluded);
            if occluded {
                continue;
            }
            // Mitsuba's `ds.pdf` and `emitter_val` include the light selection.
            let mis = if es.delta {
                1.0
            } else {
                mis_power(es.pdf * sel_pdf * frac_lum, bsdf_pdf * frac_bsdf) * weight_lum
            };
            result += f * es.weight * (mis / sel_pdf);
        }
    }

    // BSDF sampling: keep the directions that reach an emitter.
    for j in 0..bsdf_samples {
        let base = dims::direct_bsdf_base(emitter_samples, j);
        let u_lobe = sampler.sample_1d(key, base + dims::DIRECT_LOBE);
        let u_dir = sampler.sample_2d(key, base + dims::DIRECT_BSDF_2D);
        let Some(bs) = bsdf.sample(sp, wi, u_lobe, u_dir) else {
            continue;
        };
        if bs.weight == Rgb::ZERO {
            continue;
        }
        let d = si.frame.to_world(bs.wo);
        let r = si.spawn_ray(d);
        stats.rays += 1;
        let hit2 = scene.intersect(&r);
        log.closest(scene, &r, hit2.is_some());
        let (le, em_pdf) = match hit2 {
            None => match scene.environment() {
                Some((_, env)) => env.eval_pdf_environment(d),
                None => continue,
            },
            Some(h) => match h.emitter {
                Some(ei) => {
                    let e = &emitters[ei as usize];
                    (
                        e.eval_surface(h.frame.n, -d),
                        e.pdf_surface(si.p, h.p, h.frame.n, d, h.t),
                    )
                }
                None => continue,
            },
        };
        if le == Rgb::ZERO {
            continue;
        }
        let em_pdf = if bs.delta { 0.0 } else { em_pdf * sel_pdf };
        let mis = mis_power(bs.pdf * frac_bsdf, em_pdf * frac_lum) * weight_bsdf;
        result += bs.weight * le * mis;
    }
    result
}
