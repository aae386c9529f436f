//! `bumpmap`, `normalmap`, `blendbsdf`, `pplastic` and textured microfacet roughness:
//!
//! * point values of `eval` and `pdf` against Mitsuba 3.9.1 (`scalar_rgb`,
//!   `data/bsdf-values/mitsuba-adapters.json` by `scripts/bsdf-adapter-values.py`) on tilted
//!   shading frames with arbitrary dp/du, dp/dv — with an anisotropic nested conductor, so
//!   the perturbed tangent's orientation is checked as well as its normal;
//! * sampling matches the claimed pdf (χ²) for each adapter and for textured roughness;
//! * the sample weight is `eval / pdf` (with Mitsuba's bump shadowing term in both);
//! * the height-field gradient is the derivative of `eval_1` (finite differences);
//! * a flat height field and the neutral normal-map texel change nothing;
//! * textured roughness equals the constant-roughness BSDF with the texture's value there.

mod common;

use common::chi2::{Chi2Test, Domain};
use common::rng;
use ptlab::bsdf::{Bsdf, MicrofacetKind, ShadingPoint};
use ptlab::math::{Frame, Mat3, Rgb, Vec2, Vec3};
use ptlab::texture::{Bitmap, BitmapOptions, Texture};
use rand::RngExt;

/// χ² tests in this binary (Šidák's correction).
const N_CHI2: usize = 13;

fn v3(v: &serde_json::Value) -> Vec3 {
    let a: Vec<f32> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    Vec3::new(a[0], a[1], a[2])
}

fn bitmap(texels: &serde_json::Value) -> Texture {
    let rows = texels.as_array().unwrap();
    let (h, w) = (rows.len(), rows[0].as_array().unwrap().len());
    let pixels = rows
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(v3))
        .collect();
    Texture::Bitmap(Bitmap {
        width: w as u32,
        height: h as u32,
        pixels,
        options: BitmapOptions {
            raw: true,
            ..BitmapOptions::default()
        },
    })
}

fn c(v: f32) -> Texture {
    Texture::Constant(Rgb::splat(v))
}

fn rc_aniso() -> Bsdf {
    Bsdf::RoughConductor {
        distribution: MicrofacetKind::Ggx,
        alpha_u: c(0.05),
        alpha_v: c(0.4),
        eta: Rgb::new(0.2, 0.9, 1.1),
        k: Rgb::new(3.9, 2.4, 1.6),
        specular_reflectance: c(1.0),
        sample_visible: true,
    }
}

fn roughplastic() -> Bsdf {
    Bsdf::RoughPlastic(Box::new(ptlab::bsdf::roughplastic::RoughPlastic::new(
        MicrofacetKind::Ggx,
        0.2,
        true,
        1.49 / 1.000277,
        Texture::Constant(Rgb::new(0.6, 0.3, 0.1)),
        c(1.0),
        false,
    )))
}

fn diffuse() -> Bsdf {
    Bsdf::Diffuse {
        reflectance: Texture::Constant(Rgb::new(0.7, 0.5, 0.3)),
    }
}

fn pplastic(
    kind: MicrofacetKind,
    alpha: Texture,
    visible: bool,
    eta: f32,
    kd: Texture,
    ks: Option<Texture>,
) -> Bsdf {
    Bsdf::PPlastic(Box::new(ptlab::bsdf::pplastic::PPlastic::new(
        kind,
        alpha.clone(),
        alpha,
        visible,
        eta,
        kd,
        ks,
    )))
}

struct Fixture {
    heights: Texture,
    normals: Texture,
    surfaces: Vec<ShadingPoint>,
    doc: serde_json::Value,
}

fn fixture() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/bsdf-values/mitsuba-adapters.json"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let surfaces = doc["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let uv = v3(&serde_json::json!([s["uv"][0], s["uv"][1], 0.0]));
            ShadingPoint {
                uv: Vec2::new(uv.x, uv.y),
                frame: Frame {
                    s: v3(&s["s"]),
                    t: v3(&s["t"]),
                    n: v3(&s["n"]),
                },
                ng: v3(&s["ng"]),
                dp_du: v3(&s["dp_du"]),
                dp_dv: v3(&s["dp_dv"]),
                attrs: ptlab::texture::NO_ATTRIBUTES,
            }
        })
        .collect();
    Fixture {
        heights: bitmap(&doc["heights"]),
        normals: bitmap(&doc["normals"]),
        surfaces,
        doc,
    }
}

fn named(fx: &Fixture, name: &str) -> Bsdf {
    match name {
        "bump-rc-aniso" => Bsdf::BumpMap {
            height: fx.heights.clone(),
            scale: 0.6,
            nested: Box::new(rc_aniso()),
        },
        "bump-roughplastic" => Bsdf::BumpMap {
            height: fx.heights.clone(),
            scale: 1.0,
            nested: Box::new(roughplastic()),
        },
        "normalmap-rc-aniso" => Bsdf::NormalMap {
            normals: fx.normals.clone(),
            nested: Box::new(rc_aniso()),
        },
        "normalmap-diffuse" => Bsdf::NormalMap {
            normals: fx.normals.clone(),
            nested: Box::new(diffuse()),
        },
        "rc-textured-alpha" => Bsdf::RoughConductor {
            distribution: MicrofacetKind::Beckmann,
            alpha_u: fx.heights.clone(),
            alpha_v: Texture::Checkerboard {
                color0: Rgb::splat(0.05),
                color1: Rgb::splat(0.3),
                to_uv: Mat3::IDENTITY,
            },
            eta: Rgb::new(0.2, 0.9, 1.1),
            k: Rgb::new(3.9, 2.4, 1.6),
            specular_reflectance: c(1.0),
            sample_visible: true,
        },
        "rd-textured-alpha" => Bsdf::RoughDielectric {
            distribution: MicrofacetKind::Ggx,
            alpha_u: fx.heights.clone(),
            alpha_v: fx.heights.clone(),
            eta: 1.5 / 1.000277,
            specular_reflectance: c(1.0),
            specular_transmittance: c(1.0),
            sample_visible: true,
        },
        "pplastic-default" => pplastic(
            MicrofacetKind::Beckmann,
            c(0.1),
            true,
            1.49 / 1.000277,
            c(0.5),
            None,
        ),
        "pplastic-ggx-specular" => pplastic(
            MicrofacetKind::Ggx,
            c(0.25),
            true,
            1.6 / 1.000277,
            Texture::Constant(Rgb::new(0.3, 0.6, 0.2)),
            Some(Texture::Constant(Rgb::new(0.9, 0.8, 0.7))),
        ),
        "pplastic-textured-alpha" => pplastic(
            MicrofacetKind::Beckmann,
            fx.heights.clone(),
            false,
            1.49 / 1.000277,
            c(0.5),
            None,
        ),
        "blend-textured" => Bsdf::Blend {
            weight: fx.heights.clone(),
            bsdfs: Box::new([diffuse(), rc_aniso()]),
        },
        "blend-0.3" => Bsdf::Blend {
            weight: c(0.3),
            bsdfs: Box::new([roughplastic(), diffuse()]),
        },
        other => panic!("unknown fixture BSDF {other}"),
    }
}

/// Point values against Mitsuba. Tolerance 2·10⁻³ relative (above a 10⁻⁴ floor): the
/// fixture's frames are f64 in the JSON and f32 here, the roughplastic tables differ in
/// their last digits (see `bsdf_plastic.rs`), and the sharp anisotropic lobe (α 0.05)
/// amplifies rounding of the perturbed frame.
#[test]
fn eval_and_pdf_match_mitsuba_point_values() {
    let fx = fixture();
    let mut n = 0;
    let mut nonzero = 0;
    let mut worst = 0f32;
    for rec in fx.doc["records"].as_array().unwrap() {
        let name = rec["bsdf"].as_str().unwrap();
        let b = named(&fx, name);
        let sp = &fx.surfaces[rec["surface"].as_u64().unwrap() as usize];
        let (wi, wo) = (v3(&rec["wi"]), v3(&rec["wo"]));
        let (want_f, want_p) = (v3(&rec["eval"]), rec["pdf"].as_f64().unwrap() as f32);
        let (f, p) = b.eval_pdf(sp, wi, wo);
        let (f2, p2) = (b.eval(sp, wi, wo), b.pdf(sp, wi, wo));
        assert!(
            (f - f2).abs().max_element() <= 1e-6 * f.max_element() && (p - p2).abs() <= 1e-6 * p
        );
        let scale = want_f.max(Rgb::splat(1e-4));
        let rel_f = ((f - want_f).abs() / scale).max_element();
        let rel_p = (p - want_p).abs() / want_p.max(1e-4);
        worst = worst.max(rel_f).max(rel_p);
        assert!(
            rel_f < 2e-3 && rel_p < 2e-3,
            "{name} surface {} wi {wi} wo {wo}: eval {f} vs Mitsuba {want_f}, pdf {p} vs {want_p}",
            rec["surface"]
        );
        nonzero += (want_f.max_element() > 0.0) as usize;
        n += 1;
    }
    eprintln!(
        "{n} Mitsuba point values ({nonzero} non-zero), worst relative difference {worst:.2e}"
    );
    assert_eq!(n, 495);
    assert!(nonzero > 150, "the fixture must exercise non-zero values");
}

/// The bitmap's `eval_1_grad` is the derivative of its bilinear `eval_1` (central
/// differences inside a texel cell, where the interpolant is smooth).
#[test]
fn height_gradient_is_the_derivative_of_eval_1() {
    let fx = fixture();
    let h = 1e-3f32;
    for uv in [
        Vec2::new(0.37, 0.61),
        Vec2::new(0.83, 0.12),
        Vec2::new(0.55, 0.9),
    ] {
        let g = fx.heights.eval_1_grad(uv);
        let du = (fx.heights.eval_1(uv + Vec2::new(h, 0.0))
            - fx.heights.eval_1(uv - Vec2::new(h, 0.0)))
            / (2.0 * h);
        let dv = (fx.heights.eval_1(uv + Vec2::new(0.0, h))
            - fx.heights.eval_1(uv - Vec2::new(0.0, h)))
            / (2.0 * h);
        assert!(
            (g.x - du).abs() < 2e-2 * (1.0 + du.abs())
                && (g.y - dv).abs() < 2e-2 * (1.0 + dv.abs()),
            "uv {uv}: grad {g} vs finite differences ({du}, {dv})"
        );
    }
}

/// A constant height field and a neutral normal-map texel (0.5, 0.5, 1) leave the nested
/// BSDF unchanged (up to the re-orthogonalised tangent, which an isotropic BSDF ignores).
#[test]
fn neutral_perturbations_change_nothing() {
    let fx = fixture();
    let flat = Bsdf::BumpMap {
        height: c(0.7),
        scale: 3.0,
        nested: Box::new(roughplastic()),
    };
    let neutral = Bsdf::NormalMap {
        normals: Texture::Constant(Rgb::new(0.5, 0.5, 1.0)),
        nested: Box::new(roughplastic()),
    };
    let plain = roughplastic();
    let mut r = rng(7);
    for sp in &fx.surfaces {
        for _ in 0..200 {
            let wi = ptlab::warp::square_to_cosine_hemisphere([r.random(), r.random()]);
            let wo = ptlab::warp::square_to_cosine_hemisphere([r.random(), r.random()]);
            let (f0, p0) = plain.eval_pdf(sp, wi, wo);
            for b in [&flat, &neutral] {
                let (f, p) = b.eval_pdf(sp, wi, wo);
                assert!(
                    (f - f0).abs().max_element() <= 1e-4 * (1.0 + f0.max_element())
                        && (p - p0).abs() <= 1e-4 * (1.0 + p0),
                    "{b:?}: {f} {p} vs {f0} {p0}"
                );
            }
        }
    }
}

/// Textured roughness at a point is the constant-roughness BSDF with the texture's
/// `eval_1` there.
#[test]
fn textured_roughness_is_pointwise_constant_roughness() {
    let fx = fixture();
    let tex = named(&fx, "rc-textured-alpha");
    let mut r = rng(11);
    for sp in &fx.surfaces {
        let au = fx.heights.eval_1(sp.uv);
        let av = if let Bsdf::RoughConductor { alpha_v, .. } = &tex {
            alpha_v.eval_1(sp.uv)
        } else {
            unreachable!()
        };
        let konst = Bsdf::RoughConductor {
            distribution: MicrofacetKind::Beckmann,
            alpha_u: c(au),
            alpha_v: c(av),
            eta: Rgb::new(0.2, 0.9, 1.1),
            k: Rgb::new(3.9, 2.4, 1.6),
            specular_reflectance: c(1.0),
            sample_visible: true,
        };
        for _ in 0..100 {
            let wi = ptlab::warp::square_to_cosine_hemisphere([r.random(), r.random()]);
            let wo = ptlab::warp::square_to_cosine_hemisphere([r.random(), r.random()]);
            assert_eq!(tex.eval_pdf(sp, wi, wo), konst.eval_pdf(sp, wi, wo));
        }
    }
}

fn chi2(name: &str, b: &Bsdf, sp: &ShadingPoint, wi: Vec3, seed: u64) {
    let t = Chi2Test::new(name, Domain::sphere(), N_CHI2);
    let mut r = rng(seed);
    // Lobe variates drawn independently: multi-lobe BSDFs (roughplastic, roughdielectric)
    // report the mixture's density.
    let mut r_lobe = rng(seed + 1000);
    let res = t.run(
        |u| b.sample(sp, wi, r_lobe.random(), u).map(|s| s.wo),
        |wo| b.pdf(sp, wi, wo) as f64,
        &mut r,
    );
    if let Err(e) = res {
        panic!("{e}");
    }
}

/// Sampling through a perturbed frame has the density `pdf` reports (the side test that
/// rejects directions below the true surface included), and textured roughness samples
/// its pointwise distribution.
#[test]
fn chi2_adapters_and_textured_roughness() {
    let fx = fixture();
    let wi = Vec3::new(0.4, -0.3, 0.866).normalize();
    let cases = [
        ("bump-roughplastic", 1, 1u64),
        ("bump-rc-aniso", 2, 2),
        ("normalmap-rc-aniso", 1, 3),
        ("normalmap-diffuse", 2, 4),
        ("rc-textured-alpha", 0, 5),
        ("rc-textured-alpha", 2, 6),
        ("rd-textured-alpha", 1, 7),
        ("rd-textured-alpha", 0, 8),
        ("pplastic-ggx-specular", 1, 9),
        ("pplastic-textured-alpha", 2, 10),
        ("blend-textured", 0, 11),
        ("blend-0.3", 2, 12),
    ];
    for (name, s, seed) in cases {
        let b = named(&fx, name);
        chi2(
            &format!("{name} @ surface {s}"),
            &b,
            &fx.surfaces[s],
            wi,
            seed,
        );
    }
}

/// `sample`'s weight is `eval / pdf` at the sampled direction, and its pdf is `pdf`'s.
/// (For `blendbsdf` only where no child is a delta: see
/// [`blend_sample_with_a_delta_child_matches_mitsuba`].)
#[test]
fn sample_weight_is_eval_over_pdf() {
    let fx = fixture();
    let mut r = rng(21);
    for name in [
        "bump-rc-aniso",
        "bump-roughplastic",
        "normalmap-rc-aniso",
        "normalmap-diffuse",
        "rc-textured-alpha",
        "pplastic-default",
        "pplastic-textured-alpha",
        "blend-textured",
        "blend-0.3",
    ] {
        let b = named(&fx, name);
        let mut checked = 0;
        for sp in &fx.surfaces {
            for _ in 0..2000 {
                let wi = ptlab::warp::square_to_cosine_hemisphere([r.random(), r.random()]);
                let Some(s) = b.sample(sp, wi, r.random(), [r.random(), r.random()]) else {
                    continue;
                };
                let (f, p) = b.eval_pdf(sp, wi, s.wo);
                if p < 1e-3 {
                    continue;
                }
                let want = f / p;
                assert!(
                    (s.weight - want).abs().max_element() <= 5e-3 * (1.0 + want.max_element()),
                    "{name}: weight {} vs eval/pdf {want}",
                    s.weight
                );
                assert!(
                    (s.pdf - p).abs() <= 5e-3 * p,
                    "{name}: pdf {} vs {p}",
                    s.pdf
                );
                checked += 1;
            }
        }
        assert!(checked > 1000, "{name}: only {checked} samples checked");
    }
}

/// `blendbsdf` samples child 1 when the lobe variate is `≤ weight` (rescaled by `1/w`) and
/// child 0 otherwise, and returns the mixture's sample as Mitsuba 3.9.1 does: `pdf =
/// wᵢ·pdfᵢ + wⱼ·pⱼ(wo)`, `weight = (wᵢ·weightᵢ·pdfᵢ + wⱼ·fⱼ(wo)) / pdf` (`src/bsdf/blendbsdf.rs`).
/// With a smooth delta-free pair that is `eval / pdf` (checked in
/// [`sample_weight_is_eval_over_pdf`]); here the delta case, where it is not: a blend of
/// rough plastic and a smooth conductor against Mitsuba's `BlendBSDF.sample` (`scalar_rgb`,
/// `n = (0, 0, 1)`, `wi = (sin 0.6, 0, cos 0.6)`, lobe variate 0.1, so the conductor is
/// taken; the values depend only on the mirror direction). The old behaviour, returning the
/// conductor's own sample (pdf 1, weight = Fresnel), fails this by 2×.
#[test]
fn blend_sample_with_a_delta_child_matches_mitsuba() {
    let plastic = Bsdf::RoughPlastic(Box::new(ptlab::bsdf::roughplastic::RoughPlastic::new(
        MicrofacetKind::Ggx,
        0.3,
        true,
        1.49 / 1.000277,
        c(0.0),
        c(1.0),
        false,
    )));
    let gold = Bsdf::Conductor {
        eta: Rgb::new(0.2, 0.9, 1.65),
        k: Rgb::new(3.0, 1.95, 1.95),
        specular_reflectance: c(1.0),
    };
    let sp = ShadingPoint {
        uv: Vec2::new(0.3, 0.3),
        frame: Frame {
            s: Vec3::X,
            t: Vec3::Y,
            n: Vec3::Z,
        },
        ng: Vec3::Z,
        dp_du: Vec3::X,
        dp_dv: Vec3::Y,
        attrs: ptlab::texture::NO_ATTRIBUTES,
    };
    let wi = Vec3::new(0.6f32.sin(), 0.0, 0.6f32.cos());
    // (weight, Mitsuba's pdf, Mitsuba's sample weight).
    let mitsuba = [
        (0.5, 1.03013, Rgb::new(0.468933, 0.271796, 0.211341)),
        (0.3, 1.04218, Rgb::new(0.294799, 0.177885, 0.142031)),
    ];
    for (w, want_pdf, want_weight) in mitsuba {
        let b = Bsdf::Blend {
            weight: c(w),
            bsdfs: Box::new([plastic.clone(), gold.clone()]),
        };
        let s = b.sample(&sp, wi, 0.1, [0.3, 0.6]).unwrap();
        assert!(s.delta, "the conductor's delta lobe is the sampled type");
        assert!(
            (s.pdf - want_pdf).abs() <= 1e-3 * want_pdf,
            "w {w}: pdf {} vs Mitsuba {want_pdf}",
            s.pdf
        );
        assert!(
            ((s.weight - want_weight).abs() / want_weight).max_element() <= 2e-3,
            "w {w}: weight {} vs Mitsuba {want_weight}",
            s.weight
        );
    }
    // A zero weight takes child 0 for every lobe variate, with its own sample unchanged.
    let b = Bsdf::Blend {
        weight: c(0.0),
        bsdfs: Box::new([plastic.clone(), gold.clone()]),
    };
    let s = b.sample(&sp, wi, 0.0, [0.3, 0.6]).unwrap();
    let want = plastic.sample(&sp, wi, 0.0, [0.3, 0.6]).unwrap();
    assert_eq!((s.wo, s.pdf, s.weight), (want.wo, want.pdf, want.weight));
}
