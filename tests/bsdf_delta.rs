//! The Dirac lobes — `conductor`, `dielectric`, `thindielectric`, `plastic`'s specular coat
//! and `mask`'s null lobe — and the white furnaces of the adapters (`twosided`, `mask`):
//! what the θ/φ histogram tests in `bsdf.rs`, `bsdf_dielectric.rs` and `bsdf_plastic.rs`
//! cannot see, because a delta lobe has no density to bin.
//!
//! Properties held:
//!
//! * **lobe choice** (the discrete part of `sample`): Pearson χ² of the outcome counts
//!   (reflect / transmit, specular / diffuse, null / nested) against probabilities computed
//!   here independently — textbook f64 Fresnel, the thin-slab series `2R / (1 + R)`,
//!   Mitsuba's plastic sampling weight from the reflectance means (`plastic.cpp`), the
//!   opacity — at significance 0.01 with Šidák's correction over the binary's tests;
//! * each delta sample goes exactly where it must (mirror, Snell, straight through), has
//!   `eval = pdf = 0` there, and its weight times its pdf is the lobe's reflectance;
//! * `conductor`: the weight is the exact unpolarised Fresnel reflectance of a complex IOR
//!   `η + ik`, evaluated here with complex f64 arithmetic at many angles;
//! * **white furnace with a known albedo**: the mean sample weight (radiance `η²` undone) is
//!   `R·ks + (1 − R)·kt` for the dielectrics, `(1 − o) + o·ρ` for a mask over a diffuse
//!   base, `ρ_front` / `ρ_back` for twosided from either side, within 5 standard errors.

mod common;

use common::chi2::chi2_sf;
use common::{rng, u2};
use ptlab::bsdf::plastic::Plastic;
use ptlab::bsdf::{Bsdf, ShadingPoint};
use ptlab::math::{Rgb, Vec2, Vec3};
use ptlab::texture::Texture;
use rand::RngExt;

const SP: ShadingPoint = ShadingPoint::at_uv(Vec2::new(0.3, 0.7));

/// Discrete χ² tests in this binary (Šidák's correction): 7 dielectric + 5 thin + 6
/// plastic + 3 mask.
const N_CHI2: usize = 21;

fn c(v: Rgb) -> Texture {
    Texture::Constant(v)
}

fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), cos_theta)
}

fn mirror(wi: Vec3) -> Vec3 {
    Vec3::new(-wi.x, -wi.y, wi.z)
}

/// Textbook unpolarised Fresnel reflectance (f64), light in `n1` hitting `n2` at `cos_i`.
fn fresnel_ref(cos_i: f64, n1: f64, n2: f64) -> f64 {
    let sin_t = n1 / n2 * (1.0 - cos_i * cos_i).max(0.0).sqrt();
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Pearson χ² of `counts` against the outcome probabilities `probs` (which sum to 1);
/// outcomes with probability 0 must never occur. Panics below the corrected significance.
fn chi2_discrete(name: &str, counts: &[u64], probs: &[f64]) {
    let n: u64 = counts.iter().sum();
    let mut chsq = 0.0;
    let mut dof = -1.0f64;
    for (&k, &p) in counts.iter().zip(probs) {
        let e = p * n as f64;
        if p == 0.0 {
            assert_eq!(k, 0, "{name}: an impossible outcome occurred");
            continue;
        }
        assert!(e >= 5.0, "{name}: expected count {e} too small for χ²");
        chsq += (k as f64 - e).powi(2) / e;
        dof += 1.0;
    }
    if dof < 1.0 {
        return; // a single possible outcome: the assertion above is the whole test
    }
    let alpha = 1.0 - 0.99f64.powf(1.0 / N_CHI2 as f64);
    let p = chi2_sf(chsq, dof);
    println!("{name}: χ² = {chsq:.2} ({dof} dof), p = {p:.3}");
    assert!(
        p >= alpha,
        "{name}: χ² = {chsq:.2} with {dof} dof, p = {p:.3e} < {alpha:.3e} (counts {counts:?}, probs {probs:?})"
    );
}

/// Mean and standard error of `f(sample)` over `n` samples (`None` counts as 0).
fn mean_se(n: usize, mut f: impl FnMut() -> f64) -> (f64, f64) {
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let x = f();
        s1 += x;
        s2 += x * x;
    }
    let m = s1 / n as f64;
    (m, ((s2 / n as f64 - m * m).max(0.0) / n as f64).sqrt())
}

fn assert_albedo(name: &str, (m, se): (f64, f64), want: f64) {
    println!("{name}: albedo {m:.5} ± {se:.5}, expected {want:.5}");
    assert!(
        (m - want).abs() <= 5.0 * se + 1e-6,
        "{name}: albedo {m} ± {se}, expected {want}"
    );
}

/// `dielectric`: reflect with probability R, refract otherwise (both sides, below and
/// beyond the critical angle), mirror / Snell directions, no density; white-furnace albedo
/// `R·ks + (1 − R)·kt` once the radiance factor `η_ti²` is undone by the tracked `η²`.
#[test]
fn dielectric_lobe_choice_and_albedo() {
    let (ks, kt) = (0.9f32, 0.4f32);
    let eta = 1.5046f32 / 1.000_277; // Mitsuba's default bk7 / air (dielectric.cpp)
    let b = Bsdf::Dielectric {
        eta,
        specular_reflectance: c(Rgb::splat(ks)),
        specular_transmittance: c(Rgb::splat(kt)),
    };
    let mut r = rng(1);
    for (cos, side) in [
        (0.95f32, 1.0f32),
        (0.5, 1.0),
        (0.08, 1.0),
        (0.95, -1.0),
        (0.8, -1.0),
        (0.76, -1.0),
        (0.3, -1.0), // total internal reflection
    ] {
        let wi = dir(cos, 0.7) * Vec3::new(1.0, 1.0, side);
        let (n1, n2) = if side > 0.0 {
            (1.0, eta as f64)
        } else {
            (eta as f64, 1.0)
        };
        let rr = fresnel_ref(cos as f64, n1, n2);
        let n = 100_000;
        let mut counts = [0u64; 2];
        let mut energy = (0.0f64, 0.0f64);
        for _ in 0..n {
            let s = b.sample(&SP, wi, r.random(), u2(&mut r)).unwrap();
            assert!(s.delta);
            assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
            assert_eq!(b.pdf(&SP, wi, s.wo), 0.0);
            let e = (s.weight.x * s.eta * s.eta) as f64;
            energy.0 += e;
            energy.1 += e * e;
            if s.wo.z * wi.z > 0.0 {
                counts[0] += 1;
                assert_eq!(s.wo, mirror(wi));
                assert_eq!(s.weight, Rgb::splat(ks));
            } else {
                counts[1] += 1;
                let (si, so) = (
                    (1.0 - (cos as f64).powi(2)).sqrt(),
                    (1.0 - (s.wo.z as f64).powi(2)).max(0.0).sqrt(),
                );
                assert!((n1 * si - n2 * so).abs() < 1e-5, "Snell");
            }
        }
        let name = format!("dielectric cos θi = {}", cos * side);
        chi2_discrete(&name, &counts, &[rr, 1.0 - rr]);
        let m = energy.0 / n as f64;
        let se = ((energy.1 / n as f64 - m * m).max(0.0) / n as f64).sqrt();
        assert_albedo(&name, (m, se), rr * ks as f64 + (1.0 - rr) * kt as f64);
    }
}

/// `thindielectric`: reflect with the slab's summed probability `R' = 2R / (1 + R)`
/// (`thindielectric.cpp`), otherwise pass straight through; albedo `R'·ks + (1 − R')·kt`
/// (no radiance scaling: the ray leaves into the medium it came from).
#[test]
fn thindielectric_lobe_choice_and_albedo() {
    let (ks, kt) = (0.7f32, 0.95f32);
    let eta = 1.5046f32 / 1.000_277;
    let b = Bsdf::ThinDielectric {
        eta,
        specular_reflectance: c(Rgb::splat(ks)),
        specular_transmittance: c(Rgb::splat(kt)),
    };
    let mut r = rng(2);
    for (cos, side) in [
        (1.0f32, 1.0f32),
        (0.6, 1.0),
        (0.1, 1.0),
        (0.6, -1.0),
        (0.1, -1.0),
    ] {
        let wi = dir(cos, 2.1) * Vec3::new(1.0, 1.0, side);
        let rr = fresnel_ref(cos as f64, 1.0, eta as f64);
        let rp = 2.0 * rr / (1.0 + rr);
        let n = 100_000;
        let mut counts = [0u64; 2];
        let mut w = (0.0f64, 0.0f64);
        for _ in 0..n {
            let s = b.sample(&SP, wi, r.random(), u2(&mut r)).unwrap();
            assert!(s.delta && s.eta == 1.0);
            assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
            if s.wo.z * wi.z > 0.0 {
                assert_eq!(s.wo, mirror(wi));
                counts[0] += 1;
                assert_eq!(s.weight, Rgb::splat(ks));
            } else {
                counts[1] += 1;
                assert_eq!(s.wo, -wi);
                assert_eq!(s.weight, Rgb::splat(kt));
            }
            let x = s.weight.x as f64;
            w.0 += x;
            w.1 += x * x;
        }
        let name = format!("thindielectric cos θi = {}", cos * side);
        chi2_discrete(&name, &counts, &[rp, 1.0 - rp]);
        let m = w.0 / n as f64;
        let se = ((w.1 / n as f64 - m * m).max(0.0) / n as f64).sqrt();
        assert_albedo(&name, (m, se), rp * ks as f64 + (1.0 - rp) * kt as f64);
    }
}

/// `plastic`: the specular coat is chosen with Mitsuba's probability
/// `F·w / (F·w + (1 − F)(1 − w))`, `w = mean(ks) / (mean(kd) + mean(ks))` (`plastic.cpp`,
/// `m_specular_sampling_weight`; means of RGB constants are channel means); the specular
/// sample is the mirror direction with `weight · pdf = ks · F`.
#[test]
fn plastic_specular_lobe_choice() {
    let air = 1.000_277f32;
    let cases = [
        (Rgb::splat(0.5), Rgb::ONE, 1.49 / air),
        (
            Rgb::new(0.7, 0.12, 0.08),
            Rgb::new(0.5, 0.4, 0.3),
            1.7 / air,
        ),
    ];
    let mut r = rng(3);
    for (ci, (kd, ks, eta)) in cases.into_iter().enumerate() {
        let b = Bsdf::Plastic(Box::new(Plastic::new(c(kd), c(ks), eta, false)));
        let mean = |v: Rgb| (v.x as f64 + v.y as f64 + v.z as f64) / 3.0;
        let w = mean(ks) / (mean(kd) + mean(ks));
        for cos in [0.9f32, 0.4, 0.05] {
            let wi = dir(cos, 1.1);
            let f = fresnel_ref(cos as f64, 1.0, eta as f64);
            let ps = f * w / (f * w + (1.0 - f) * (1.0 - w));
            let n = 100_000;
            let mut counts = [0u64; 2];
            for _ in 0..n {
                let s = b.sample(&SP, wi, r.random(), u2(&mut r)).unwrap();
                if s.delta {
                    counts[0] += 1;
                    assert_eq!(s.wo, mirror(wi));
                    let refl = s.weight * s.pdf;
                    let want = ks * f as f32;
                    assert!((refl - want).abs().max_element() < 1e-5, "{refl} vs {want}");
                } else {
                    counts[1] += 1;
                }
            }
            chi2_discrete(
                &format!("plastic {ci} cos θi = {cos}"),
                &counts,
                &[ps, 1.0 - ps],
            );
        }
    }
}

/// `mask`: the null lobe (straight through, weight 1) is taken with probability
/// `1 − opacity`, from either side; white furnace `(1 − o) + o·ρ` over a two-sided diffuse
/// base of albedo ρ.
#[test]
fn mask_null_lobe_choice_and_albedo() {
    let rho = 0.6f32;
    let d = Box::new(Bsdf::Diffuse {
        reflectance: c(Rgb::splat(rho)),
    });
    let mut r = rng(4);
    for (o, wi) in [
        (0.3f32, dir(0.7, 0.2)),
        (0.85, dir(0.2, 1.9)),
        (0.5, -dir(0.6, 0.4)),
    ] {
        let b = Bsdf::Mask {
            opacity: c(Rgb::splat(o)),
            nested: Box::new(Bsdf::TwoSided {
                front: d.clone(),
                back: d.clone(),
            }),
        };
        let n = 100_000;
        let mut counts = [0u64; 2];
        let mut w = (0.0f64, 0.0f64);
        for _ in 0..n {
            let s = b.sample(&SP, wi, r.random(), u2(&mut r)).unwrap();
            if s.delta {
                counts[0] += 1;
                assert_eq!((s.wo, s.weight, s.eta), (-wi, Rgb::ONE, 1.0));
                assert!((s.pdf - (1.0 - o)).abs() < 1e-6);
            } else {
                counts[1] += 1;
                assert!(s.wo.z * wi.z > 0.0, "the diffuse base reflects");
                assert!((s.weight - Rgb::splat(rho)).abs().max_element() < 1e-6);
            }
            let x = s.weight.x as f64;
            w.0 += x;
            w.1 += x * x;
        }
        let name = format!("mask o = {o}, wi.z = {}", wi.z);
        chi2_discrete(&name, &counts, &[1.0 - o as f64, o as f64]);
        let m = w.0 / n as f64;
        let se = ((w.1 / n as f64 - m * m).max(0.0) / n as f64).sqrt();
        assert_albedo(&name, (m, se), (1.0 - o + o * rho) as f64);
    }
}

/// `twosided` with different sides: the albedo seen from each side is that side's BSDF's —
/// here estimated by uniform-hemisphere integration of `eval` (independent of `sample`),
/// and through `sample` — 1 from the front (white diffuse), 0.3 from the back.
#[test]
fn twosided_albedo_from_each_side() {
    let diffuse = |v: f32| {
        Box::new(Bsdf::Diffuse {
            reflectance: c(Rgb::splat(v)),
        })
    };
    let b = Bsdf::TwoSided {
        front: diffuse(1.0),
        back: diffuse(0.3),
    };
    let mut r = rng(5);
    for (wi, want) in [(dir(0.6, 0.3), 1.0f64), (-dir(0.6, 0.3), 0.3)] {
        let est = mean_se(400_000, || {
            let wo = dir(r.random::<f32>(), r.random::<f32>() * std::f32::consts::TAU);
            let wo = if wi.z < 0.0 { -wo } else { wo };
            (b.eval(&SP, wi, wo).x * std::f32::consts::TAU) as f64
        });
        assert_albedo(&format!("twosided eval, wi.z = {}", wi.z), est, want);
        let sampled = mean_se(100_000, || {
            b.sample(&SP, wi, r.random(), u2(&mut r))
                .map_or(0.0, |s| s.weight.x as f64)
        });
        assert_albedo(&format!("twosided sample, wi.z = {}", wi.z), sampled, want);
    }
}

/// Minimal complex arithmetic for the independent conductor Fresnel.
#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn sqrt(self) -> C {
        let r = (self.0 * self.0 + self.1 * self.1).sqrt();
        let re = ((r + self.0) / 2.0).sqrt();
        let im = ((r - self.0) / 2.0).sqrt().copysign(self.1);
        C(re, im)
    }
    fn norm2(self) -> f64 {
        self.0 * self.0 + self.1 * self.1
    }
}

/// Unpolarised Fresnel reflectance of a conductor `n = η + ik` (from air), from the
/// amplitude coefficients with a complex refraction cosine (Born & Wolf §14.2).
fn conductor_fresnel_ref(cos_i: f64, eta: f64, k: f64) -> f64 {
    let n = C(eta, k);
    let ci = C(cos_i, 0.0);
    let sin2 = C(1.0 - cos_i * cos_i, 0.0);
    let ct = C(1.0, 0.0).sub(sin2.div(n.mul(n))).sqrt();
    let rs = ci.sub(n.mul(ct)).div(ci.add(n.mul(ct)));
    let rp = n.mul(ci).sub(ct).div(n.mul(ci).add(ct));
    0.5 * (rs.norm2() + rp.norm2())
}

/// `conductor`: a single Dirac lobe in the mirror direction with pdf 1 and weight
/// `ks · F(cos θi; η + ik)` — every named material's RGB values at seven angles, against
/// the complex-arithmetic Fresnel above (the furnace: that weight *is* the albedo); black
/// from below.
#[test]
fn conductor_weight_is_exact_fresnel() {
    let ks = Rgb::new(1.0, 0.8, 0.6);
    let mut worst = 0f64;
    for (name, eta, k) in ptlab::bsdf::named_conductors::NAMED_CONDUCTORS {
        let b = Bsdf::Conductor {
            eta: Rgb::from_array(eta),
            k: Rgb::from_array(k),
            specular_reflectance: c(ks),
        };
        for cos in [1.0f32, 0.9, 0.7, 0.5, 0.3, 0.1, 0.02] {
            let wi = dir(cos, 0.5);
            let s = b.sample(&SP, wi, 0.5, [0.2, 0.8]).unwrap();
            assert!(s.delta && s.pdf == 1.0 && s.eta == 1.0);
            assert_eq!(s.wo, mirror(wi));
            assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
            for ch in 0..3 {
                if eta[ch] == 0.0 && k[ch] == 0.0 {
                    continue; // |n| = 0 (AlSb's red channel): the formula has no value
                }
                let want =
                    ks[ch] as f64 * conductor_fresnel_ref(cos as f64, eta[ch] as f64, k[ch] as f64);
                let err = (s.weight[ch] as f64 - want).abs();
                worst = worst.max(err);
                assert!(
                    err < 2e-5,
                    "{name} cos {cos} ch {ch}: {} vs {want}",
                    s.weight[ch]
                );
            }
        }
        assert!(b.sample(&SP, -dir(0.5, 0.5), 0.5, [0.2, 0.8]).is_none());
    }
    println!("conductor Fresnel: worst absolute difference {worst:.2e}");
}
