//! BSDF properties: sampling matches the pdf (χ²), the sample weight is `eval / pdf`,
//! reciprocity, side rules, and white-furnace energy bounds.

mod common;

use common::chi2::{Chi2Test, Domain, chi2_sf};
use common::{close, rng, u2};
use ptlab::bsdf::{Bsdf, MicrofacetKind, ShadingPoint};
use ptlab::math::{Mat3, Rgb, Vec2, Vec3};
use ptlab::texture::Texture;
use rand::RngExt;

const SP: ShadingPoint = ShadingPoint::at_uv(Vec2::new(0.3, 0.7));

/// χ² tests in this binary (for Šidák's correction): 2 diffuse + 24 rough + 4 twosided.
const N_CHI2: usize = 30;

/// Relative tolerance of `sample` vs `eval`/`pdf`. Measured worst cases (20 000 samples):
/// ≤ 2·10⁻⁵ with visible-normal sampling; 2.2·10⁻³ for isotropic Beckmann full-distribution
/// sampling, whose pdf comes from the closed form `(1 − u) / (π α² cos³θ)` in f32 while
/// `pdf()` re-evaluates `D(m) cos θm` from the reconstructed half vector (Mitsuba computes
/// both the same way, so it has the same f32 discrepancy).
const TOL: f32 = 5e-3;

fn diffuse(r: f32) -> Bsdf {
    Bsdf::Diffuse {
        reflectance: Texture::Constant(Rgb::splat(r)),
    }
}

fn rough(kind: MicrofacetKind, au: f32, av: f32, visible: bool) -> Bsdf {
    Bsdf::RoughConductor {
        distribution: kind,
        alpha_u: Texture::Constant(Rgb::splat(au)),
        alpha_v: Texture::Constant(Rgb::splat(av)),
        eta: Rgb::new(0.143, 0.374, 1.442),
        k: Rgb::new(3.983, 2.385, 1.603),
        specular_reflectance: Texture::Constant(Rgb::ONE),
        sample_visible: visible,
    }
}

fn mirror_rough(kind: MicrofacetKind, alpha: f32) -> Bsdf {
    Bsdf::RoughConductor {
        distribution: kind,
        alpha_u: Texture::Constant(Rgb::splat(alpha)),
        alpha_v: Texture::Constant(Rgb::splat(alpha)),
        eta: Rgb::ZERO,
        k: Rgb::ONE,
        specular_reflectance: Texture::Constant(Rgb::ONE),
        sample_visible: true,
    }
}

fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), cos_theta)
}

fn chi2_bsdf(name: &str, bsdf: &Bsdf, wi: Vec3, seed: u64) {
    let t = Chi2Test::new(name, Domain::sphere(), N_CHI2);
    let mut r = rng(seed);
    let res = t.run(
        |u| bsdf.sample(&SP, wi, 0.5, u).map(|s| s.wo),
        |wo| bsdf.pdf(&SP, wi, wo) as f64,
        &mut r,
    );
    if let Err(e) = res {
        panic!("{e}");
    }
}

/// The χ² machinery itself: the survival function matches known quantiles.
#[test]
fn chi2_survival_function_matches_tables() {
    // χ²(10) upper 1 % point is 23.209; χ²(100) upper 1 % point is 135.807.
    assert!((chi2_sf(23.209, 10.0) - 0.01).abs() < 1e-4);
    assert!((chi2_sf(135.807, 100.0) - 0.01).abs() < 1e-4);
    assert!((chi2_sf(1.0, 2.0) - (-0.5f64).exp()).abs() < 1e-12);
}

/// Cosine-hemisphere sampling is distributed as its pdf, at two incidence angles.
#[test]
fn chi2_diffuse() {
    let b = diffuse(0.5);
    chi2_bsdf("diffuse θi≈18°", &b, dir(0.95, 0.3), 1);
    chi2_bsdf("diffuse θi≈84°", &b, dir(0.1, 2.0), 2);
}

/// roughconductor: Beckmann and GGX × isotropic and anisotropic × visible-normal sampling
/// on and off × three incidence angles (24 tests): samples follow `pdf` exactly,
/// including the mass lost below the horizon.
#[test]
fn chi2_roughconductor() {
    let mut seed = 100;
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for (au, av) in [(0.3, 0.3), (0.15, 0.5)] {
            for visible in [true, false] {
                for cos_i in [0.95, 0.5, 0.1] {
                    let b = rough(kind, au, av, visible);
                    let name = format!("{kind:?} α=({au},{av}) visible={visible} cosθi={cos_i}");
                    seed += 1;
                    chi2_bsdf(&name, &b, dir(cos_i, 0.7), seed);
                }
            }
        }
    }
}

/// twosided: the back side samples the back BSDF mirrored, from both sides.
#[test]
fn chi2_twosided() {
    let b = Bsdf::TwoSided {
        front: Box::new(diffuse(0.8)),
        back: Box::new(rough(MicrofacetKind::Ggx, 0.2, 0.4, true)),
    };
    chi2_bsdf("twosided front", &b, dir(0.6, 1.0), 200);
    chi2_bsdf("twosided back", &b, -dir(0.6, 1.0), 201);
    chi2_bsdf("twosided back grazing", &b, -dir(0.15, 4.0), 202);
    let same = Bsdf::TwoSided {
        front: Box::new(rough(MicrofacetKind::Beckmann, 0.3, 0.3, false)),
        back: Box::new(rough(MicrofacetKind::Beckmann, 0.3, 0.3, false)),
    };
    chi2_bsdf("twosided same, back", &same, -dir(0.8, 2.5), 203);
}

fn all_bsdfs() -> Vec<(String, Bsdf)> {
    let mut v = vec![
        ("diffuse".to_string(), diffuse(0.7)),
        (
            "diffuse checkerboard".to_string(),
            Bsdf::Diffuse {
                reflectance: Texture::Checkerboard {
                    color0: Rgb::new(0.1, 0.2, 0.3),
                    color1: Rgb::new(0.9, 0.8, 0.7),
                    to_uv: Mat3::IDENTITY,
                },
            },
        ),
    ];
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for visible in [true, false] {
            v.push((
                format!("{kind:?} iso vis={visible}"),
                rough(kind, 0.25, 0.25, visible),
            ));
            v.push((
                format!("{kind:?} aniso vis={visible}"),
                rough(kind, 0.1, 0.6, visible),
            ));
        }
    }
    v.push((
        "twosided".into(),
        Bsdf::TwoSided {
            front: Box::new(diffuse(0.5)),
            back: Box::new(rough(MicrofacetKind::Ggx, 0.3, 0.3, true)),
        },
    ));
    v
}

/// `sample().weight == eval(wo) / pdf(wo)` and `sample().pdf == pdf(wo)` at random inputs
/// (both sides for twosided); `eval_pdf` agrees with `eval` and `pdf`.
#[test]
fn sample_weight_is_eval_over_pdf() {
    let mut r = rng(7);
    for (name, b) in all_bsdfs() {
        let mut checked = 0;
        let (mut max_pdf_err, mut max_w_err) = (0.0f32, 0.0f32);
        for _ in 0..20_000 {
            let mut wi = dir(
                r.random::<f32>().max(1e-3),
                r.random::<f32>() * std::f32::consts::TAU,
            );
            if matches!(b, Bsdf::TwoSided { .. }) && r.random::<f32>() < 0.5 {
                wi.z = -wi.z;
            }
            let Some(s) = b.sample(&SP, wi, r.random(), u2(&mut r)) else {
                continue;
            };
            assert!(!s.delta && s.eta == 1.0);
            let (f, pdf) = (b.eval(&SP, wi, s.wo), b.pdf(&SP, wi, s.wo));
            if pdf < 1e-3 || s.wo.z.abs() < 1e-3 {
                continue; // grazing: cancellation dominates the comparison
            }
            max_pdf_err = max_pdf_err.max((s.pdf - pdf).abs() / pdf);
            let w = f / pdf;
            for c in 0..3 {
                max_w_err = max_w_err.max((s.weight[c] - w[c]).abs() / w[c].abs().max(1e-4));
            }
            let (f2, pdf2) = b.eval_pdf(&SP, wi, s.wo);
            assert!(
                (f2 - f).abs().max_element() <= 1e-6 * f.max_element().max(1.0)
                    && close(pdf2, pdf, 1e-6, 0.0)
            );
            checked += 1;
        }
        println!("{name}: max rel. error pdf {max_pdf_err:.2e}, weight {max_w_err:.2e}");
        assert!(
            max_pdf_err < TOL && max_w_err < TOL,
            "{name}: pdf {max_pdf_err}, weight {max_w_err}"
        );
        assert!(checked > 5_000, "{name}: only {checked} samples checked");
    }
}

/// `f = eval / cos θo` is symmetric in its arguments (Helmholtz reciprocity) for diffuse and
/// roughconductor (Mitsuba's model is reciprocal: symmetric half vector, separable G).
#[test]
fn reciprocity() {
    let mut r = rng(8);
    for (name, b) in all_bsdfs() {
        if matches!(b, Bsdf::TwoSided { .. }) {
            continue;
        }
        for _ in 0..5_000 {
            let wi = dir(
                r.random::<f32>().max(0.05),
                r.random::<f32>() * std::f32::consts::TAU,
            );
            let wo = dir(
                r.random::<f32>().max(0.05),
                r.random::<f32>() * std::f32::consts::TAU,
            );
            let a = b.eval(&SP, wi, wo) / wo.z;
            let c = b.eval(&SP, wo, wi) / wi.z;
            for k in 0..3 {
                assert!(
                    close(a[k], c[k], 1e-3, 1e-6),
                    "{name}: f(wi,wo) {a:?} vs f(wo,wi) {c:?}"
                );
            }
        }
    }
}

/// Reflection-only BSDFs are zero (eval and pdf) when wi and wo lie on different sides, and
/// one-sided ones are black from below (no sample either).
#[test]
fn side_rules() {
    let mut r = rng(9);
    for (name, b) in all_bsdfs() {
        let two = matches!(b, Bsdf::TwoSided { .. });
        for _ in 0..2_000 {
            let wi = dir(
                r.random::<f32>().max(1e-3),
                r.random::<f32>() * std::f32::consts::TAU,
            );
            let wo = -dir(
                r.random::<f32>().max(1e-3),
                r.random::<f32>() * std::f32::consts::TAU,
            );
            assert_eq!(b.eval(&SP, wi, wo), Rgb::ZERO, "{name}");
            assert_eq!(b.pdf(&SP, wi, wo), 0.0, "{name}");
            assert_eq!(b.eval(&SP, -wo, -wi), Rgb::ZERO, "{name}");
            if !two {
                assert!(
                    b.sample(&SP, -wi, 0.5, u2(&mut r)).is_none(),
                    "{name}: sampled from below"
                );
                assert_eq!(
                    b.eval(&SP, -wi, wo),
                    Rgb::ZERO,
                    "{name}: not black from below"
                );
            } else {
                assert_ne!(b.eval(&SP, -wi, wo), Rgb::ZERO, "{name}: back side black");
            }
        }
    }
    assert!(diffuse(0.5).has_smooth() && rough(MicrofacetKind::Ggx, 0.1, 0.1, true).has_smooth());
    let cond = Bsdf::Conductor {
        eta: Rgb::ZERO,
        k: Rgb::ONE,
        specular_reflectance: Texture::Constant(Rgb::ONE),
    };
    assert!(!cond.has_smooth());
    let two = |f: Bsdf, b: Bsdf| Bsdf::TwoSided {
        front: Box::new(f),
        back: Box::new(b),
    };
    assert!(!two(cond.clone(), cond.clone()).has_smooth());
    assert!(two(cond, diffuse(0.5)).has_smooth());
}

/// White furnace, diffuse: with reflectance 1, `∫ eval dωo = 1`. Estimated by uniform
/// hemisphere Monte Carlo (independent of the BSDF's sampler): the estimator `2π · eval`
/// has variance 1/3, so with 10⁶ samples 5σ = 2.9·10⁻³.
#[test]
fn white_furnace_diffuse() {
    let b = diffuse(1.0);
    let mut r = rng(10);
    let wi = dir(0.4, 1.0);
    let n = 1_000_000;
    let mut sum = 0.0f64;
    for _ in 0..n {
        let z = r.random::<f32>();
        let wo = dir(z, r.random::<f32>() * 2.0 * std::f32::consts::PI);
        sum += (b.eval(&SP, wi, wo).x * 2.0 * std::f32::consts::PI) as f64;
    }
    let est = sum / n as f64;
    assert!((est - 1.0).abs() < 2.9e-3, "{est}");
}

/// White furnace, smooth conductor: eta = 0 (Mitsuba's default eta 0, k 1) is a perfect
/// mirror, so the sampled weight equals `specular_reflectance` exactly and the direction
/// is the mirror direction; a gold-like conductor at normal incidence gives the hand value
/// `((n−1)² + k²) / ((n+1)² + k²)` per channel.
#[test]
fn conductor_mirror_and_fresnel() {
    let b = Bsdf::Conductor {
        eta: Rgb::ZERO,
        k: Rgb::ONE,
        specular_reflectance: Texture::Constant(Rgb::new(1.0, 0.5, 0.25)),
    };
    for c in [1.0, 0.6, 0.2, 0.01] {
        let wi = dir(c, 0.4);
        let s = b.sample(&SP, wi, 0.5, [0.3, 0.3]).unwrap();
        assert!(s.delta && s.pdf == 1.0);
        assert_eq!(s.wo, Vec3::new(-wi.x, -wi.y, wi.z));
        assert_eq!(s.weight, Rgb::new(1.0, 0.5, 0.25));
        assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
        assert_eq!(b.pdf(&SP, wi, s.wo), 0.0);
    }
    let gold = Bsdf::Conductor {
        eta: Rgb::new(0.143, 0.374, 1.442),
        k: Rgb::new(3.983, 2.385, 1.603),
        specular_reflectance: Texture::Constant(Rgb::ONE),
    };
    let s = gold.sample(&SP, Vec3::Z, 0.5, [0.5, 0.5]).unwrap();
    let hand = |n: f32, k: f32| ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
    let e = Rgb::new(hand(0.143, 3.983), hand(0.374, 2.385), hand(1.442, 1.603));
    assert!(
        (s.weight - e).abs().max_element() < 1e-5,
        "{:?} vs {e:?}",
        s.weight
    );
}

/// Albedo `∫ eval dωo` by an independent tensor-product Gauss–Legendre quadrature in
/// (θo, φo) — 1024 θ nodes (dense enough for α = 0.1) × 256 φ nodes.
fn albedo_quadrature(b: &Bsdf, wi: Vec3) -> f64 {
    let gl = |n: usize, a: f64, bnd: f64| -> Vec<(f64, f64)> {
        // 4-point Gauss–Legendre on n panels.
        let x = [
            -0.861_136_311_594_053,
            -0.339_981_043_584_856,
            0.339_981_043_584_856,
            0.861_136_311_594_053,
        ];
        let w = [
            0.347_854_845_137_454,
            0.652_145_154_862_546,
            0.652_145_154_862_546,
            0.347_854_845_137_454,
        ];
        let h = (bnd - a) / n as f64;
        (0..n)
            .flat_map(|i| {
                (0..4).map(move |j| (a + h * (i as f64 + 0.5 + 0.5 * x[j]), 0.5 * h * w[j]))
            })
            .collect()
    };
    let thetas = gl(256, 0.0, std::f64::consts::FRAC_PI_2);
    let phis = gl(64, 0.0, 2.0 * std::f64::consts::PI);
    let mut acc = 0.0;
    for &(t, wt) in &thetas {
        for &(p, wp) in &phis {
            let wo = Vec3::new(
                (t.sin() * p.cos()) as f32,
                (t.sin() * p.sin()) as f32,
                t.cos() as f32,
            );
            acc += wt * wp * t.sin() * b.eval(&SP, wi, wo).x as f64;
        }
    }
    acc
}

/// Albedo by the sampler: mean of `weight` (rejected samples count 0), with its standard
/// error.
fn albedo_sampled(b: &Bsdf, wi: Vec3, seed: u64) -> (f64, f64) {
    let mut r = rng(seed);
    let n = 1_000_000;
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let w = b
            .sample(&SP, wi, 0.5, u2(&mut r))
            .map_or(0.0, |s| s.weight.x as f64);
        s1 += w;
        s2 += w * w;
    }
    let m = s1 / n as f64;
    (m, ((s2 / n as f64 - m * m) / n as f64).sqrt())
}

/// White furnace, roughconductor with a perfectly reflecting Fresnel (eta 0): the albedo
/// never exceeds 1 and matches values recorded from the quadrature of `eval`:
/// * GGX α = 0.1, normal incidence: 0.98830 (cross-checked by a 1D quadrature of
///   `∫ D(m) cos θm G1(wo) dm` in Python). Single-scattering GGX with Mitsuba's separable
///   Smith G loses 1.2 % here — the "≥ 0.99" one might expect does not hold for this model;
///   we assert ≥ 0.985.
/// * GGX α = 1, θi = 80°: 0.52290 — about half the energy is lost (no multiple scattering).
/// * Beckmann α = 0.5, θi = 60°: 0.87142.
///
/// The mean sample weight (an independent code path: the sampler) must agree with the
/// quadrature within 5 standard errors + 10⁻³ for GGX. For Beckmann the tolerance adds
/// 0.35 %: Mitsuba's visible-normal sampler draws the *exact* Beckmann visible-normal
/// density, while its `pdf` (and so the weight) uses the rational approximation of G1
/// (< 0.35 % error), so the estimator is off by up to that much — in Mitsuba as here.
#[test]
fn white_furnace_roughconductor() {
    let cases = [
        (MicrofacetKind::Ggx, 0.1, 1.0f32, 0.98830),
        (
            MicrofacetKind::Ggx,
            1.0,
            (80f32).to_radians().cos(),
            0.52290,
        ),
        (MicrofacetKind::Beckmann, 0.5, 0.5, 0.87142),
    ];
    for (i, (kind, alpha, cos_i, expected)) in cases.into_iter().enumerate() {
        let b = mirror_rough(kind, alpha);
        let wi = dir(cos_i, 0.3);
        let q = albedo_quadrature(&b, wi);
        let (m, se) = albedo_sampled(&b, wi, 300 + i as u64);
        println!("{kind:?} α={alpha} cosθi={cos_i}: quadrature {q:.5}, sampled {m:.5} ± {se:.5}");
        assert!(q <= 1.0 + 1e-3 && m <= 1.0 + 1e-3, "albedo above 1");
        let approx = if kind == MicrofacetKind::Beckmann {
            0.0035 * q
        } else {
            0.0
        };
        assert!(
            (q - m).abs() < 5.0 * se + 1e-3 + approx,
            "quadrature {q} vs sampled {m}"
        );
        assert!(
            (q - expected).abs() < 2e-4,
            "albedo {q} vs recorded {expected}"
        );
    }
    let q = albedo_quadrature(&mirror_rough(MicrofacetKind::Ggx, 0.1), Vec3::Z);
    assert!(q >= 0.985, "{q}");
}
