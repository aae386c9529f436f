//! Mitsuba's dielectric family (`dielectric`, `thindielectric`, `roughdielectric`):
//! directions against Snell's law, the lobe split against an independent f64 Fresnel,
//! weights, `eta`, total internal reflection, χ² of the rough sampler over the whole sphere
//! (both hemispheres), eval/pdf/weight consistency, the loader's parameters and defaults,
//! and a white furnace through a closed glass sphere.

mod common;

use common::chi2::{Chi2Test, Domain};
use common::*;
use ptlab::bsdf::{Bsdf, MicrofacetKind, ShadingPoint};
use ptlab::emitter::Emitter;
use ptlab::math::{Rgb, Vec2, Vec3};
use ptlab::sampler::Independent;
use ptlab::scene::{self, Scene};
use ptlab::texture::Texture;
use rand::RngExt;

const SP: ShadingPoint = ShadingPoint::at_uv(Vec2::new(0.3, 0.7));

fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), cos_theta)
}

fn glass(eta: f32, r: Rgb, t: Rgb) -> Bsdf {
    Bsdf::Dielectric {
        eta,
        specular_reflectance: Texture::Constant(r),
        specular_transmittance: Texture::Constant(t),
    }
}

fn thin(eta: f32, r: Rgb, t: Rgb) -> Bsdf {
    Bsdf::ThinDielectric {
        eta,
        specular_reflectance: Texture::Constant(r),
        specular_transmittance: Texture::Constant(t),
    }
}

/// Textbook unpolarised Fresnel reflectance in f64, independent of Mitsuba's formulation:
/// light in medium `n1` hits medium `n2` at `cos_i` (> 0); 1 under total internal
/// reflection.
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

fn sin_theta(v: Vec3) -> f64 {
    ((v.x as f64).powi(2) + (v.y as f64).powi(2)).sqrt()
}

/// `dielectric` at several angles from both sides, for η = 1.5046/1.000277 (Mitsuba's
/// default) and η = 1.333: the lobe probabilities are Fresnel R and 1 − R (to 2·10⁻⁶ of
/// the f64 reference), reflection mirrors `wi`, refraction obeys Snell's law
/// (η_i sin θi = η_t sin θt, to 10⁻⁵), stays in the plane of incidence on the far side and
/// is a unit vector; weights are `specular_reflectance` and `specular_transmittance · η_ti²`
/// (Mitsuba's radiance-mode solid-angle compression), `eta` is η_it for refraction, 1 for
/// reflection; everything is a delta lobe and `eval`/`pdf` vanish.
#[test]
fn dielectric_snell_fresnel_weights_eta() {
    let kr = Rgb::new(0.9, 0.8, 0.7);
    let kt = Rgb::new(0.2, 0.4, 0.6);
    for eta in [1.5046f32 / 1.000_277, 1.333] {
        let b = glass(eta, kr, kt);
        assert!(!b.has_smooth() && b.has_transmission());
        for cos in [1.0f32, 0.9, 0.7, 0.5, 0.3, 0.1, 0.02] {
            for side in [1.0f32, -1.0] {
                let wi = dir(cos, 0.8) * Vec3::new(1.0, 1.0, side);
                let (n_i, n_t) = if side > 0.0 {
                    (1.0, eta as f64)
                } else {
                    (eta as f64, 1.0)
                };
                let r_ref = fresnel_ref(cos as f64, n_i, n_t);
                // Reflection (u_lobe = 0 ≤ R always, R > 0 here).
                let s = b.sample(&SP, wi, 0.0, [0.5, 0.5]).unwrap();
                assert!(s.delta && s.eta == 1.0);
                assert_eq!(s.wo, Vec3::new(-wi.x, -wi.y, wi.z));
                assert!(
                    (s.pdf as f64 - r_ref).abs() < 2e-6,
                    "R {} vs {r_ref}",
                    s.pdf
                );
                assert_eq!(s.weight, kr);
                assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
                assert_eq!(b.pdf(&SP, wi, s.wo), 0.0);
                if r_ref >= 1.0 {
                    // Total internal reflection: every u_lobe reflects.
                    let s = b.sample(&SP, wi, 0.999_999, [0.5, 0.5]).unwrap();
                    assert_eq!((s.pdf, s.eta), (1.0, 1.0));
                    continue;
                }
                let s = b.sample(&SP, wi, 0.999_999, [0.5, 0.5]).unwrap();
                assert!(s.delta);
                assert!(
                    (s.pdf as f64 - (1.0 - r_ref)).abs() < 2e-6,
                    "T {} vs {}",
                    s.pdf,
                    1.0 - r_ref
                );
                let eta_it = (n_t / n_i) as f32;
                assert!((s.eta - eta_it).abs() < 1e-6 * eta_it);
                assert!((s.wo.length() - 1.0).abs() < 1e-5);
                assert!(s.wo.z * wi.z < 0.0, "refraction stays on the incident side");
                // Snell.
                let (si, so) = (sin_theta(wi), sin_theta(s.wo));
                assert!((n_i * si - n_t * so).abs() < 1e-5, "Snell: {si} {so}");
                // In the plane of incidence, tangentially opposite to wi.
                let t_dot = (wi.x * s.wo.x + wi.y * s.wo.y) as f64;
                assert!(si == 0.0 || (t_dot + si * so).abs() < 1e-5);
                let e2 = (n_i / n_t) as f32;
                let w = kt * (e2 * e2);
                assert!(
                    (s.weight - w).abs().max_element() < 1e-6,
                    "{:?} vs {w:?}",
                    s.weight
                );
            }
        }
    }
}

/// The lobe choice is `u_lobe ≤ R`: over 200 000 uniform `u_lobe` the reflected fraction
/// is R within 5σ, and the expected radiance-mode weight times the `η²` the path tracer
/// tracks, `R + T · η_ti² · η_it²`, is 1 — nothing is lost or created at a white interface.
#[test]
fn dielectric_lobe_split_and_energy() {
    let eta = 1.5f32;
    let b = glass(eta, Rgb::ONE, Rgb::ONE);
    let mut r = rng(41);
    for wi in [
        dir(0.8, 0.1),
        dir(0.2, 2.0),
        -dir(0.9, 1.0),
        -dir(0.75, 3.0),
    ] {
        let n = 200_000;
        let (mut refl, mut energy) = (0usize, 0.0f64);
        let mut r_prob = 0.0;
        for _ in 0..n {
            let s = b.sample(&SP, wi, r.random::<f32>(), u2(&mut r)).unwrap();
            if s.wo.z * wi.z > 0.0 {
                refl += 1;
                r_prob = s.pdf as f64;
            } else {
                r_prob = 1.0 - s.pdf as f64;
            }
            energy += (s.weight.x * s.eta * s.eta) as f64;
        }
        let frac = refl as f64 / n as f64;
        let se = (r_prob * (1.0 - r_prob) / n as f64).sqrt();
        assert!(
            (frac - r_prob).abs() <= 5.0 * se + 1e-9,
            "{frac} vs {r_prob}"
        );
        assert!(
            (energy / n as f64 - 1.0).abs() < 1e-5,
            "{}",
            energy / n as f64
        );
    }
    // Beyond the critical angle from inside (sin θc = 1/1.5, cos θc = 0.745): all reflect.
    for cos in [0.7f32, 0.5, 0.1] {
        for u in [0.0f32, 0.5, 0.999_999] {
            let s = b.sample(&SP, -dir(cos, 0.4), u, [0.1, 0.9]).unwrap();
            assert_eq!((s.pdf, s.eta, s.weight), (1.0, 1.0, Rgb::ONE));
            assert!(s.wo.z < 0.0);
        }
    }
    // Index-matched interface: everything passes straight through, weight 1 (for
    // `u_lobe > 0`: Mitsuba's test `u_lobe <= R` picks reflection at u_lobe = 0 exactly,
    // with pdf 0, and so do we).
    let m = glass(1.0, Rgb::ONE, Rgb::ONE);
    let wi = dir(0.6, 1.3);
    let s = m.sample(&SP, wi, 0.5, [0.5, 0.5]).unwrap();
    assert_eq!((s.pdf, s.eta, s.weight), (1.0, 1.0, Rgb::ONE));
    assert!((s.wo + wi).length() < 1e-6);
}

/// `thindielectric`: reflection with probability `R' = 2R/(1+R)` — checked against the
/// explicit series `R + Σ_k T² R^(2k+1)` of internal bounces in f64 — otherwise `wo = −wi`
/// undeflected; the same from both sides; `eta` 1 and no radiance scaling.
#[test]
fn thindielectric_slab_series() {
    let kr = Rgb::new(0.5, 0.6, 0.7);
    let kt = Rgb::new(0.9, 0.3, 0.1);
    let eta = 1.5046f32 / 1.000_277;
    let b = thin(eta, kr, kt);
    assert!(!b.has_smooth() && b.has_transmission());
    for cos in [1.0f32, 0.8, 0.5, 0.2, 0.05] {
        let r = fresnel_ref(cos as f64, 1.0, eta as f64);
        let t = 1.0 - r;
        let series = r + (0..200).map(|k| t * t * r.powi(2 * k + 1)).sum::<f64>();
        for side in [1.0f32, -1.0] {
            let wi = dir(cos, 2.2) * Vec3::new(1.0, 1.0, side);
            let s = b.sample(&SP, wi, 0.0, [0.5, 0.5]).unwrap();
            assert!(s.delta && s.eta == 1.0);
            assert_eq!(s.wo, Vec3::new(-wi.x, -wi.y, wi.z));
            assert!(
                (s.pdf as f64 - series).abs() < 3e-6,
                "{} vs {series}",
                s.pdf
            );
            assert_eq!(s.weight, kr);
            let s = b.sample(&SP, wi, 0.999_999, [0.5, 0.5]).unwrap();
            assert!(s.delta && s.eta == 1.0);
            assert_eq!(s.wo, -wi);
            assert!((s.pdf as f64 - (1.0 - series)).abs() < 3e-6);
            assert_eq!(s.weight, kt);
            assert_eq!(b.eval(&SP, wi, s.wo), Rgb::ZERO);
            assert_eq!(b.pdf(&SP, wi, s.wo), 0.0);
        }
    }
}

/// White furnace through refraction: a closed glass sphere (η = 1.5, white `specular_*`)
/// in a constant environment of radiance 1 must be invisible. Without Russian roulette
/// (`rr_depth = −1`, `max_depth = 200`) every camera path enters and leaves the sphere, so
/// its `η_ti²` factors cancel and each sample is 1 up to f32 rounding: every pixel mean is
/// within 10⁻⁴ of 1. With roulette from depth 1 (which sees the `η²`-compensated
/// throughput) the image mean is within 4 standard errors and 0.5 % of 1.
#[test]
fn white_furnace_glass_sphere() {
    for (rr_depth, spp) in [(-1, 8), (1, 32)] {
        let cam = look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y);
        let mut d = empty_scene(32, 32, cam, 30.0, 200);
        d.integrator.rr_depth = rr_depth;
        d.bsdfs.push(glass(1.5, Rgb::ONE, Rgb::ONE));
        emitter(
            &mut d,
            Emitter::Constant {
                radiance: Vec3::ONE,
            },
        );
        d.spheres.push(sphere(Vec3::ZERO, 1.0, 0, None));
        let scene = Scene::build(d).unwrap();
        let film = render(&scene, &Independent::new(11), spp, 2);
        assert_eq!(film.dropped(), 0);
        let (mut sum, mut var) = (0.0f64, 0.0f64);
        for p in &film.pixels {
            let (m, se) = (p.mean(), p.std_error());
            for c in 0..3 {
                if rr_depth < 0 {
                    assert!((m[c] - 1.0).abs() < 1e-4, "pixel mean {}", m[c]);
                }
                sum += m[c];
                var += se[c] * se[c];
            }
        }
        let n = (film.pixels.len() * 3) as f64;
        let (mean, se) = (sum / n, var.sqrt() / n);
        assert!(
            (mean - 1.0).abs() <= 4.0 * se + 1e-5,
            "furnace mean {mean} ± {se}"
        );
        assert!((mean - 1.0).abs() < 0.005, "furnace mean {mean}");
    }
}

/// The radiance-mode factor itself: seen from *inside* a glass sphere (η = 1.5) in the
/// same furnace, the environment is `η² · 1 = 2.25` — radiance divided by n² is what is
/// conserved along a path, so crossing into the sparser medium scales radiance by
/// `η_ti² = η²` (Mitsuba's `dielectric.cpp`, `TransportMode::Radiance`). Every camera path
/// leaves the sphere exactly once, so without roulette each pixel mean is 2.25 to 10⁻⁴.
/// Omitting the factor would give 1, using its inverse 1/2.25.
#[test]
fn camera_inside_glass_sees_eta_squared() {
    let cam = look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), Vec3::Y);
    let mut d = empty_scene(16, 16, cam, 60.0, 200);
    d.integrator.rr_depth = -1;
    d.bsdfs.push(glass(1.5, Rgb::ONE, Rgb::ONE));
    emitter(
        &mut d,
        Emitter::Constant {
            radiance: Vec3::ONE,
        },
    );
    d.spheres
        .push(sphere(Vec3::new(0.1, -0.2, 0.3), 3.0, 0, None));
    let scene = Scene::build(d).unwrap();
    let film = render(&scene, &Independent::new(12), 8, 2);
    assert_eq!(film.dropped(), 0);
    for p in &film.pixels {
        for m in p.mean() {
            assert!((m - 2.25).abs() < 1e-4, "pixel mean {m}");
        }
    }
}

fn load(body: &str) -> ptlab::Result<scene::SceneDesc> {
    let xml = format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="16"/>
            <integer name="height" value="16"/>
            <rfilter type="box"/>
        </film>
    </sensor>
{body}
</scene>
"#
    );
    scene::load_str(&xml, &std::env::temp_dir(), &[])
}

fn only_bsdf(body: &str) -> Bsdf {
    let d = load(&format!(
        "    <shape type=\"sphere\">\n        {body}\n    </shape>"
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    d.bsdfs[0].clone()
}

/// The loader: Mitsuba's defaults (`int_ior` "bk7" = 1.5046 over `ext_ior` "air" =
/// 1.000277, `specular_*` 1), numeric and named IORs (case-insensitive), textures, and the
/// errors Mitsuba raises (unknown IOR name, negative IOR, an IOR of the wrong type, an
/// unknown parameter, a transmissive BSDF nested in `twosided`).
#[test]
fn loader_dielectric_parameters() {
    let white = Texture::Constant(Rgb::ONE);
    for ty in ["dielectric", "thindielectric"] {
        let b = only_bsdf(&format!(r#"<bsdf type="{ty}"/>"#));
        let (eta, r, t) = match &b {
            Bsdf::Dielectric {
                eta,
                specular_reflectance,
                specular_transmittance,
            }
            | Bsdf::ThinDielectric {
                eta,
                specular_reflectance,
                specular_transmittance,
            } => (
                *eta,
                specular_reflectance.clone(),
                specular_transmittance.clone(),
            ),
            _ => panic!("{ty}: {b:?}"),
        };
        assert_eq!(ty == "dielectric", matches!(b, Bsdf::Dielectric { .. }));
        assert_eq!(eta, 1.5046f32 / 1.000_277f32);
        assert_eq!(format!("{r:?}"), format!("{white:?}"));
        assert_eq!(format!("{t:?}"), format!("{white:?}"));
    }
    let b = only_bsdf(
        r#"<bsdf type="dielectric">
            <string name="int_ior" value="Water"/>
            <float name="ext_ior" value="1.0"/>
            <rgb name="specular_reflectance" value="0.5, 0.25, 1"/>
            <float name="specular_transmittance" value="0.75"/>
        </bsdf>"#,
    );
    let Bsdf::Dielectric {
        eta,
        specular_reflectance,
        specular_transmittance,
    } = b
    else {
        panic!("{b:?}")
    };
    assert_eq!(eta, 1.333);
    assert_eq!(
        format!("{specular_reflectance:?}"),
        format!("{:?}", Texture::Constant(Rgb::new(0.5, 0.25, 1.0)))
    );
    assert_eq!(
        format!("{specular_transmittance:?}"),
        format!("{:?}", Texture::Constant(Rgb::splat(0.75)))
    );
    let b = only_bsdf(
        r#"<bsdf type="thindielectric"><string name="int_ior" value="diamond"/><string name="ext_ior" value="water"/></bsdf>"#,
    );
    assert!(matches!(b, Bsdf::ThinDielectric { eta, .. } if eta == 2.419f32 / 1.333f32));

    let err = |body: &str| {
        load(&format!("    <shape type=\"sphere\">{body}</shape>"))
            .expect_err("must not load")
            .to_string()
    };
    let e = err(r#"<bsdf type="dielectric"><string name="int_ior" value="glass"/></bsdf>"#);
    assert!(e.contains("\"glass\"") && e.contains("bk7"), "{e}");
    let e = err(r#"<bsdf type="dielectric"><float name="ext_ior" value="-1"/></bsdf>"#);
    // The parser's domain check (`scene/domains.rs`) names the parameter and its domain.
    assert!(
        e.contains("ext_ior = -1") && e.contains("expected a finite number > 0"),
        "{e}"
    );
    let e = err(r#"<bsdf type="dielectric"><rgb name="int_ior" value="1.5"/></bsdf>"#);
    assert!(e.contains("int_ior"), "{e}");
    let e = err(r#"<bsdf type="thindielectric"><float name="eta" value="1.5"/></bsdf>"#);
    assert!(e.contains("eta"), "{e}");
    let e = err(r#"<bsdf type="twosided"><bsdf type="dielectric"/></bsdf>"#);
    assert!(e.contains("transmission"), "{e}");
}

/// A small XML scene with a `dielectric` sphere (water in air) on a diffuse floor under a
/// constant sky loads, builds and renders finite, non-negative pixels.
#[test]
fn xml_scene_with_dielectric_renders() {
    let d = load(
        r#"    <integrator type="path"><integer name="max_depth" value="12"/></integrator>
    <emitter type="constant"><rgb name="radiance" value="1, 1, 1"/></emitter>
    <shape type="sphere">
        <float name="radius" value="0.8"/>
        <bsdf type="dielectric"><string name="int_ior" value="water"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="5"/><rotate x="1" angle="-90"/><translate value="0, -0.8, 0"/></transform>
        <bsdf type="diffuse"/>
    </shape>"#,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(d.bsdfs[0], Bsdf::Dielectric { eta, .. } if eta == 1.333f32 / 1.000_277f32));
    let scene = Scene::build(d).unwrap();
    let film = render(&scene, &Independent::new(3), 8, 2);
    assert_eq!(film.dropped(), 0);
    for p in &film.pixels {
        let m = p.mean();
        assert!(m.iter().all(|v| v.is_finite() && *v >= 0.0));
    }
}

fn rough_glass(kind: MicrofacetKind, au: f32, av: f32, visible: bool) -> Bsdf {
    Bsdf::RoughDielectric {
        distribution: kind,
        alpha_u: Texture::Constant(Rgb::splat(au)),
        alpha_v: Texture::Constant(Rgb::splat(av)),
        eta: 1.5,
        specular_reflectance: Texture::Constant(Rgb::ONE),
        specular_transmittance: Texture::Constant(Rgb::ONE),
        sample_visible: visible,
    }
}

/// χ² tests in this binary (Šidák's correction).
const N_CHI2: usize = 18;

/// roughdielectric χ² over the full sphere (reflection and refraction together; the lobe
/// variate `u_lobe` is drawn per sample): Beckmann and GGX × visible-normal sampling on
/// and off × `wi` from outside (near-normal and 73°) and inside (37°, and 66°, beyond the
/// critical angle of 41.8° for normal microfacets) with α = 0.3, plus two anisotropic
/// cases. Samples follow `pdf`, including the mass lost to shadowing.
#[test]
fn chi2_roughdielectric() {
    let mut cases = Vec::new();
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for visible in [true, false] {
            for wi in [dir(0.9, 0.7), dir(0.3, 0.7), -dir(0.8, 0.7), -dir(0.4, 0.7)] {
                cases.push((kind, 0.3, 0.3, visible, wi));
            }
        }
    }
    cases.push((MicrofacetKind::Ggx, 0.1, 0.4, true, dir(0.6, 1.9)));
    cases.push((MicrofacetKind::Beckmann, 0.4, 0.15, false, -dir(0.85, 0.4)));
    assert_eq!(cases.len(), N_CHI2);
    for (i, (kind, au, av, visible, wi)) in cases.into_iter().enumerate() {
        let b = rough_glass(kind, au, av, visible);
        let name = format!("{kind:?} α=({au},{av}) visible={visible} wi={wi:?}");
        let t = Chi2Test::new(name, Domain::sphere(), N_CHI2);
        let mut r = rng(500 + i as u64);
        let mut r_lobe = rng(900 + i as u64);
        let res = t.run(
            |u| b.sample(&SP, wi, r_lobe.random::<f32>(), u).map(|s| s.wo),
            |wo| b.pdf(&SP, wi, wo) as f64,
            &mut r,
        );
        if let Err(e) = res {
            panic!("{e}");
        }
    }
}

/// Mitsuba's roughdielectric sampler without visible normals draws `m` from the widened
/// distribution `D_s` (α × (1.2 − 0.2 √|cos θi|)) and its `pdf` says so, but its weight is
/// Walter's `G |wi·m| / (|cos θi| cos θm)`, which is `eval / pdf` only for `D_s = D`: the
/// weight is `eval / pdf · D_s(m) / D(m)`. ptlab reproduces this (see
/// `src/bsdf/roughdielectric.rs`); this is the ratio (1 with visible normals).
fn mitsuba_weight_ratio(
    kind: MicrofacetKind,
    au: f32,
    av: f32,
    visible: bool,
    wi: Vec3,
    wo: Vec3,
) -> f32 {
    use ptlab::bsdf::microfacet::MicrofacetDistribution;
    if visible {
        return 1.0;
    }
    let reflect = wi.z * wo.z > 0.0;
    let eta = if wi.z > 0.0 { 1.5 } else { 1.0 / 1.5 };
    let m = (wi + wo * if reflect { 1.0 } else { eta }).normalize();
    let m = m * m.z.signum();
    let d = MicrofacetDistribution::new(kind, au, av, false);
    let mut ds = d;
    let k = 1.2 - 0.2 * wi.z.abs().sqrt();
    ds.alpha_u *= k;
    ds.alpha_v *= k;
    ds.eval(m) / d.eval(m)
}

/// roughdielectric: `sample().weight == eval / pdf` (times Mitsuba's ratio above without
/// visible normals), `sample().pdf == pdf`, `eval_pdf` agrees with both, `eta` is 1 for reflection and η_it (1.5 from outside, 1/1.5 from
/// inside) for refraction, at random `wi` on both sides.
#[test]
fn roughdielectric_sample_matches_eval_pdf() {
    let mut r = rng(77);
    for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
        for visible in [true, false] {
            for (au, av) in [(0.25, 0.25), (0.1, 0.5)] {
                let b = rough_glass(kind, au, av, visible);
                assert!(b.has_smooth() && b.has_transmission());
                let (mut max_pdf_err, mut max_w_err, mut checked) = (0.0f32, 0.0f32, 0);
                for _ in 0..20_000 {
                    let mut wi = dir(
                        r.random::<f32>().max(1e-3),
                        r.random::<f32>() * std::f32::consts::TAU,
                    );
                    if r.random::<f32>() < 0.5 {
                        wi.z = -wi.z;
                    }
                    let Some(s) = b.sample(&SP, wi, r.random(), u2(&mut r)) else {
                        continue;
                    };
                    assert!(!s.delta);
                    let expected_eta = if s.wo.z * wi.z > 0.0 {
                        1.0
                    } else if wi.z > 0.0 {
                        1.5
                    } else {
                        1.0 / 1.5
                    };
                    assert!((s.eta - expected_eta).abs() < 1e-6, "eta {}", s.eta);
                    let (f, pdf) = (b.eval(&SP, wi, s.wo), b.pdf(&SP, wi, s.wo));
                    if pdf < 1e-3 || s.wo.z.abs() < 1e-3 {
                        continue; // grazing: cancellation dominates the comparison
                    }
                    max_pdf_err = max_pdf_err.max((s.pdf - pdf).abs() / pdf);
                    let w = f / pdf * mitsuba_weight_ratio(kind, au, av, visible, wi, s.wo);
                    for c in 0..3 {
                        max_w_err =
                            max_w_err.max((s.weight[c] - w[c]).abs() / w[c].abs().max(1e-4));
                    }
                    let (f2, pdf2) = b.eval_pdf(&SP, wi, s.wo);
                    assert!(f2 == f && pdf2 == pdf);
                    checked += 1;
                }
                println!(
                    "{kind:?} ({au},{av}) vis={visible}: pdf {max_pdf_err:.2e}, weight {max_w_err:.2e}"
                );
                // As tests/bsdf.rs: Beckmann full-distribution sampling has the f32
                // discrepancy of its closed-form pdf (Mitsuba shares it).
                assert!(
                    max_pdf_err < 5e-3 && max_w_err < 5e-3,
                    "{kind:?} ({au},{av}) vis={visible}: pdf {max_pdf_err}, weight {max_w_err}"
                );
                assert!(checked > 5_000, "only {checked} samples checked");
            }
        }
    }
}

/// Energy of roughdielectric with white `specular_*`: the mean of `weight · η²` (the
/// radiance factor undone, i.e. the fraction of energy scattered) never exceeds 1, and for
/// a nearly smooth surface (GGX α = 0.02) it is 1 within 1 % — the smooth limit.
#[test]
fn roughdielectric_energy() {
    for (alpha, lo) in [(0.02f32, 0.99), (0.3, 0.7), (0.8, 0.3)] {
        for wi in [dir(1.0, 0.0), dir(0.5, 1.0), -dir(0.9, 2.0), -dir(0.5, 0.3)] {
            let b = rough_glass(MicrofacetKind::Ggx, alpha, alpha, true);
            let mut r = rng(31);
            let n = 200_000;
            let (mut s1, mut s2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let w = b
                    .sample(&SP, wi, r.random(), u2(&mut r))
                    .map_or(0.0, |s| (s.weight.x * s.eta * s.eta) as f64);
                s1 += w;
                s2 += w * w;
            }
            let m = s1 / n as f64;
            let se = ((s2 / n as f64 - m * m) / n as f64).sqrt();
            println!("α={alpha} wi={wi:?}: {m:.5} ± {se:.5}");
            assert!(
                m <= 1.0 + 5.0 * se + 1e-4,
                "α={alpha} wi={wi:?}: {m} ± {se}"
            );
            assert!(m >= lo, "α={alpha} wi={wi:?}: {m}");
        }
    }
}

/// Loader: `roughdielectric` takes the dielectric IORs (defaults bk7/air) and the
/// microfacet parameters (defaults beckmann, α = 0.1, sample_visible true); equal IORs are
/// an error, as in Mitsuba.
#[test]
fn loader_roughdielectric() {
    let b = only_bsdf(r#"<bsdf type="roughdielectric"/>"#);
    let Bsdf::RoughDielectric {
        distribution,
        alpha_u,
        alpha_v,
        eta,
        sample_visible,
        ..
    } = b
    else {
        panic!("{b:?}")
    };
    assert_eq!(distribution, MicrofacetKind::Beckmann);
    assert_eq!(
        (
            alpha_u.eval_1(Vec2::ZERO),
            alpha_v.eval_1(Vec2::ZERO),
            sample_visible
        ),
        (0.1, 0.1, true)
    );
    assert_eq!(eta, 1.5046f32 / 1.000_277f32);
    let b = only_bsdf(
        r#"<bsdf type="roughdielectric"><string name="distribution" value="GGX"/>
            <float name="alpha_u" value="0.2"/><float name="alpha_v" value="0.4"/>
            <boolean name="sample_visible" value="false"/>
            <float name="int_ior" value="1.7"/><string name="ext_ior" value="water"/></bsdf>"#,
    );
    assert!(matches!(
        b,
        Bsdf::RoughDielectric {
            distribution: MicrofacetKind::Ggx,
            ref alpha_u,
            ref alpha_v,
            sample_visible: false,
            eta,
            ..
        } if eta == 1.7f32 / 1.333f32
            && alpha_u.eval_1(Vec2::ZERO) == 0.2
            && alpha_v.eval_1(Vec2::ZERO) == 0.4
    ));
    let e = load(
        r#"<shape type="sphere"><bsdf type="roughdielectric"><float name="int_ior" value="1.2"/><float name="ext_ior" value="1.2"/></bsdf></shape>"#,
    )
    .expect_err("equal IORs")
    .to_string();
    assert!(e.contains("differ"), "{e}");
    let e = load(
        r#"<shape type="sphere"><bsdf type="roughdielectric"><float name="alpha_u" value="0.2"/></bsdf></shape>"#,
    )
    .expect_err("alpha_u alone")
    .to_string();
    assert!(e.contains("alpha_v"), "{e}");
}
