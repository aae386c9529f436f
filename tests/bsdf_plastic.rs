//! `plastic`, `roughplastic` and `mask` (Mitsuba 3's `plastic.cpp`, `roughplastic.cpp`,
//! `mask.cpp`). Properties held:
//!
//! * `sample` draws directions with the density `pdf` claims (χ², Mitsuba chi2-suite style;
//!   delta lobes — plastic's specular, mask's null — are rejected from the histogram and
//!   their probability is missing from `pdf`, which the test's sample count accounts for);
//! * the sample weight is `eval / pdf` (smooth lobes), and the delta lobes carry exactly
//!   their Fresnel reflectance / pass-through;
//! * white furnace: a white (ρ = 1) smooth plastic conserves energy — its albedo is 1 up to
//!   the error of Mitsuba's Fdr fits, because reciprocity makes `1 − Fdr(η) = η² (1 − Fdr(1/η))`;
//!   a rough plastic's Monte Carlo albedo equals an independent quadrature of `eval`;
//! * `eval` and `pdf` equal Mitsuba 3.9.1's at 20 direction pairs per configuration
//!   (`data/bsdf-values/mitsuba.json`, by `scripts/bsdf-values.py`), which checks the
//!   precomputed rough-coating tables against Mitsuba's own.

mod common;

use common::chi2::{Chi2Test, Domain};
use common::{rng, u2};
use ptlab::bsdf::fresnel::fresnel_dielectric;
use ptlab::bsdf::plastic::Plastic;
use ptlab::bsdf::roughplastic::RoughPlastic;
use ptlab::bsdf::{Bsdf, MicrofacetKind, ShadingPoint};
use ptlab::math::{Rgb, Vec2, Vec3};
use ptlab::texture::Texture;
use rand::RngExt;

const SP: ShadingPoint = ShadingPoint::at_uv(Vec2::new(0.5, 0.5));

/// χ² tests in this binary (Šidák's correction): 2 plastics × 3 + 3 rough × 3 + 3 masks.
const N_CHI2: usize = 18;

const AIR: f32 = 1.000_277;

fn c(v: f32) -> Texture {
    Texture::Constant(Rgb::splat(v))
}

fn rgb(r: f32, g: f32, b: f32) -> Texture {
    Texture::Constant(Rgb::new(r, g, b))
}

fn plastic_default() -> Bsdf {
    Bsdf::Plastic(Box::new(Plastic::new(c(0.5), c(1.0), 1.49 / AIR, false)))
}

fn plastic_red_nonlinear() -> Bsdf {
    Bsdf::Plastic(Box::new(Plastic::new(
        rgb(0.7, 0.12, 0.08),
        c(1.0),
        1.7 / AIR,
        true,
    )))
}

fn rough_default() -> Bsdf {
    Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
        MicrofacetKind::Beckmann,
        0.1,
        true,
        1.49 / AIR,
        c(0.5),
        c(1.0),
        false,
    )))
}

fn rough_ggx() -> Bsdf {
    Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
        MicrofacetKind::Ggx,
        0.3,
        true,
        1.49 / AIR,
        rgb(0.1, 0.25, 0.7),
        rgb(0.9, 0.8, 0.7),
        false,
    )))
}

fn rough_beckmann_nonlinear() -> Bsdf {
    Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
        MicrofacetKind::Beckmann,
        0.5,
        false,
        1.33 / AIR,
        rgb(0.8, 0.5, 0.2),
        c(1.0),
        true,
    )))
}

fn mask_rough() -> Bsdf {
    Bsdf::Mask {
        opacity: c(0.3),
        nested: Box::new(Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
            MicrofacetKind::Ggx,
            0.2,
            true,
            1.49 / AIR,
            c(0.5),
            c(1.0),
            false,
        )))),
    }
}

fn mask_twosided_diffuse() -> Bsdf {
    let d = Box::new(Bsdf::Diffuse {
        reflectance: c(0.6),
    });
    Bsdf::Mask {
        opacity: c(0.7),
        nested: Box::new(Bsdf::TwoSided {
            front: d.clone(),
            back: d,
        }),
    }
}

fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

/// χ² of the smooth part of `bsdf.sample` (lobe variate random) against `pdf`.
fn chi2(name: &str, bsdf: &Bsdf, wi: Vec3, seed: u64) {
    let t = Chi2Test::new(name, Domain::sphere(), N_CHI2);
    let mut r = rng(seed);
    let mut lobe = rng(seed ^ 0x5eed);
    let res = t.run(
        |u| {
            bsdf.sample(&SP, wi, lobe.random::<f32>(), u)
                .filter(|s| !s.delta)
                .map(|s| s.wo)
        },
        |wo| bsdf.pdf(&SP, wi, wo) as f64,
        &mut r,
    );
    if let Err(e) = res {
        panic!("{e}");
    }
}

#[test]
fn chi2_plastic() {
    for (i, theta) in [10.0f32, 50.0, 80.0].into_iter().enumerate() {
        let wi = dir(theta, 30.0);
        chi2(
            &format!("plastic θi={theta}"),
            &plastic_default(),
            wi,
            10 + i as u64,
        );
        chi2(
            &format!("plastic red nonlinear θi={theta}"),
            &plastic_red_nonlinear(),
            wi,
            20 + i as u64,
        );
    }
}

#[test]
fn chi2_roughplastic() {
    for (i, theta) in [10.0f32, 50.0, 80.0].into_iter().enumerate() {
        let wi = dir(theta, 30.0);
        for (j, (n, b)) in [
            ("beckmann 0.1", rough_default()),
            ("ggx 0.3", rough_ggx()),
            ("beckmann 0.5 all normals", rough_beckmann_nonlinear()),
        ]
        .into_iter()
        .enumerate()
        {
            chi2(
                &format!("roughplastic {n} θi={theta}"),
                &b,
                wi,
                100 + 10 * j as u64 + i as u64,
            );
        }
    }
}

#[test]
fn chi2_mask() {
    chi2(
        "mask(0.3, roughplastic) θi=40",
        &mask_rough(),
        dir(40.0, 10.0),
        200,
    );
    chi2(
        "mask(0.7, twosided diffuse) θi=40",
        &mask_twosided_diffuse(),
        dir(40.0, 10.0),
        201,
    );
    // From below: the two-sided nested BSDF answers, the null lobe still passes through.
    chi2(
        "mask(0.7, twosided diffuse) θi=140",
        &mask_twosided_diffuse(),
        dir(140.0, 10.0),
        202,
    );
}

fn all() -> Vec<(&'static str, Bsdf)> {
    vec![
        ("plastic", plastic_default()),
        ("plastic red nonlinear", plastic_red_nonlinear()),
        ("roughplastic beckmann", rough_default()),
        ("roughplastic ggx", rough_ggx()),
        (
            "roughplastic beckmann nonlinear",
            rough_beckmann_nonlinear(),
        ),
        ("mask roughplastic", mask_rough()),
        ("mask twosided diffuse", mask_twosided_diffuse()),
    ]
}

/// Smooth samples: weight = eval / pdf, and (except `mask`, whose sample keeps the nested
/// pdf exactly as Mitsuba's) the sample's pdf is `pdf(wo)`. Delta samples: plastic's
/// specular lobe carries `F(cos θi) / P(specular)` with `pdf = P(specular)`; mask's null lobe
/// goes straight through with weight 1 and `pdf = 1 − opacity`.
#[test]
fn sample_weight_is_eval_over_pdf() {
    let mut r = rng(7);
    for (name, b) in all() {
        let (mut smooth, mut delta) = (0, 0);
        for _ in 0..20_000 {
            let ct: f32 = r.random::<f32>() * 2.0 - 1.0;
            let wi = dir(ct.acos().to_degrees(), r.random::<f32>() * 360.0);
            let Some(s) = b.sample(&SP, wi, r.random(), u2(&mut r)) else {
                continue;
            };
            if s.delta {
                delta += 1;
                match &b {
                    Bsdf::Plastic(_) => {
                        let f = fresnel_dielectric(
                            wi.z,
                            if name.contains("red") {
                                1.7 / AIR
                            } else {
                                1.49 / AIR
                            },
                        )
                        .0;
                        assert_eq!(s.wo, Vec3::new(-wi.x, -wi.y, wi.z), "{name}");
                        let reflectance = s.weight * s.pdf;
                        assert!(
                            (reflectance - Rgb::splat(f)).abs().max_element() < 1e-5,
                            "{name}: {reflectance} vs F {f}"
                        );
                    }
                    Bsdf::Mask { .. } => {
                        assert_eq!((s.wo, s.weight), (-wi, Rgb::ONE), "{name}");
                        let o = if name.contains("rough") { 0.3 } else { 0.7 };
                        assert!((s.pdf - (1.0 - o)).abs() < 1e-6, "{name}");
                    }
                    _ => panic!("{name}: unexpected delta sample"),
                }
                continue;
            }
            smooth += 1;
            let (f, p) = b.eval_pdf(&SP, wi, s.wo);
            assert!(
                (b.eval(&SP, wi, s.wo) - f).abs().max_element() <= 1e-6 * f.max_element().max(1.0),
                "{name}"
            );
            assert!(
                (b.pdf(&SP, wi, s.wo) - p).abs() <= 1e-6 * p.max(1.0),
                "{name}"
            );
            assert!(p > 0.0, "{name}: sampled wo has pdf 0");
            let w = f / p;
            let rel = ((s.weight - w).abs() / w.max(Rgb::splat(1e-3))).max_element();
            assert!(
                rel < 1e-3,
                "{name}: weight {} vs eval/pdf {w} (wi {wi}, wo {})",
                s.weight,
                s.wo
            );
            if !matches!(b, Bsdf::Mask { .. }) {
                assert!(
                    (s.pdf - p).abs() <= 1e-4 * p,
                    "{name}: sample pdf {} vs pdf {p}",
                    s.pdf
                );
            }
        }
        assert!(
            smooth > 1000 && (delta > 100 || name.contains("roughplastic")),
            "{name}: {smooth} smooth, {delta} delta"
        );
    }
}

/// Monte Carlo albedo `E[weight]` at incidence `wi` (delta lobes included).
fn mc_albedo(b: &Bsdf, wi: Vec3, n: usize, seed: u64) -> Rgb {
    let mut r = rng(seed);
    let mut acc = [0f64; 3];
    for _ in 0..n {
        if let Some(s) = b.sample(&SP, wi, r.random(), u2(&mut r)) {
            for (a, w) in acc.iter_mut().zip(s.weight.to_array()) {
                *a += w as f64;
            }
        }
    }
    Rgb::new(
        (acc[0] / n as f64) as f32,
        (acc[1] / n as f64) as f32,
        (acc[2] / n as f64) as f32,
    )
}

/// A white smooth plastic conserves energy: the light not reflected specularly, `1 − F_i`,
/// enters, and all of it comes out again, since `(1 − Fdr_ext) / (η² (1 − Fdr_int)) = 1`
/// for exact hemispherical Fresnel averages. Mitsuba's fits make the ratio
/// 0.9098 / 0.9087 = 1.0012 at η = 1.49, so the albedo must be within 0.3 % of 1.
#[test]
fn white_furnace_smooth_plastic() {
    let b = Bsdf::Plastic(Box::new(Plastic::new(c(1.0), c(1.0), 1.49 / AIR, false)));
    for (i, theta) in [0.0f32, 30.0, 60.0, 85.0].into_iter().enumerate() {
        let a = mc_albedo(&b, dir(theta, 0.0), 400_000, 40 + i as u64);
        assert!((a.x - 1.0).abs() < 3e-3, "θi = {theta}: albedo {a}");
    }
}

/// Rough plastic: the Monte Carlo albedo through `sample` equals an independent quadrature
/// of `eval` over the hemisphere (midpoint rule, 400 × 800 cells in (cos θ, φ)), at several
/// incidences; and it stays below 1 for a white base (the single-scattering microfacet
/// coating only loses energy).
#[test]
fn roughplastic_albedo_matches_quadrature_of_eval() {
    let white = Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
        MicrofacetKind::Ggx,
        0.3,
        true,
        1.49 / AIR,
        c(1.0),
        c(1.0),
        false,
    )));
    for (name, b) in [
        ("white ggx 0.3", white),
        ("ggx colour", rough_ggx()),
        ("beckmann", rough_default()),
    ] {
        for (i, theta) in [10.0f32, 45.0, 75.0].into_iter().enumerate() {
            let wi = dir(theta, 0.0);
            let mc = mc_albedo(&b, wi, 400_000, 60 + i as u64);
            let (nz, np) = (400, 800);
            let mut q = [0f64; 3];
            for iz in 0..nz {
                let z = (iz as f64 + 0.5) / nz as f64;
                for ip in 0..np {
                    let phi = 2.0 * std::f64::consts::PI * (ip as f64 + 0.5) / np as f64;
                    let s = (1.0 - z * z).sqrt();
                    let wo = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32);
                    let f = b.eval(&SP, wi, wo);
                    for (a, v) in q.iter_mut().zip(f.to_array()) {
                        *a += v as f64;
                    }
                }
            }
            let cell = 2.0 * std::f64::consts::PI / (nz * np) as f64;
            for (ch, (qc, mc)) in q.iter().zip(mc.to_array()).enumerate() {
                let quad = qc * cell;
                let m = mc as f64;
                // Beckmann α 0.1 is peaked: the midpoint rule resolves it to ≈ 1 %.
                let tol = if name == "beckmann" { 0.02 } else { 0.01 };
                assert!(
                    (m - quad).abs() < tol * quad.max(0.05),
                    "{name} θi={theta} ch{ch}: MC {m} vs quadrature {quad}"
                );
                if name.starts_with("white") {
                    assert!(m < 1.0, "{name} θi={theta}: albedo {m} > 1");
                }
            }
        }
    }
}

/// Point values against Mitsuba 3.9.1 (`scalar_rgb`, `data/bsdf-values/mitsuba.json`).
/// Tolerance: 2·10⁻⁴ relative for the smooth plastic (f32 rounding); 2·10⁻³ for the rough
/// ones, whose transmittance tables are the same quadrature but summed in f64 here and in
/// f32 packets in Mitsuba, and whose microfacet sampling (inside the quadrature) uses
/// f32 erf/erfinv approximations.
#[test]
fn eval_and_pdf_match_mitsuba_point_values() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bsdf-values/mitsuba.json");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let bsdfs = [
        ("plastic-default", plastic_default()),
        ("plastic-red-nonlinear", plastic_red_nonlinear()),
        ("roughplastic-default", rough_default()),
        ("roughplastic-ggx", rough_ggx()),
        (
            "roughplastic-beckmann-nonlinear",
            rough_beckmann_nonlinear(),
        ),
        ("mask-0.3-roughplastic", mask_rough()),
    ];
    let v3 = |v: &serde_json::Value| {
        let a: Vec<f32> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        Vec3::new(a[0], a[1], a[2])
    };
    let mut n = 0;
    let mut worst = 0f32;
    for rec in doc["records"].as_array().unwrap() {
        let name = rec["bsdf"].as_str().unwrap();
        let b = &bsdfs
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name}"))
            .1;
        let (wi, wo) = (v3(&rec["wi"]), v3(&rec["wo"]));
        let (want_f, want_p) = (v3(&rec["eval"]), rec["pdf"].as_f64().unwrap() as f32);
        let (f, p) = b.eval_pdf(&SP, wi, wo);
        let tol = if name.starts_with("plastic") {
            2e-4
        } else {
            2e-3
        };
        let rel_f = ((f - want_f).abs() / want_f.max(Rgb::splat(1e-4))).max_element();
        let rel_p = (p - want_p).abs() / want_p.max(1e-4);
        worst = worst.max(rel_f).max(rel_p);
        assert!(
            rel_f < tol && rel_p < tol,
            "{name} wi {wi} wo {wo}: eval {f} vs {want_f}, pdf {p} vs {want_p}"
        );
        n += 1;
    }
    eprintln!("{n} Mitsuba point values, worst relative difference {worst:.2e}");
    assert_eq!(n, 120);
}
