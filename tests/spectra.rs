//! Spectra in RGB mode against Mitsuba 3.9.1's own conversion.
//!
//! `data/spectra/mitsuba-rgb.json` holds the RGB value Mitsuba's `scalar_rgb` gives each of
//! 72 `<spectrum>` properties (every wavelength:value list of the documentation scenes,
//! synthetic lists, uniform values and four `.spd` files of Mitsuba's `data/ior`) read as a
//! reflectance, an unbounded conductor IOR and an emitter radiance (`scripts/spectra-rgb.py`).
//! ptlab's `scene::spectrum` must give the same to 1e-4 (relative above 1), and the loader
//! must hand those values to the plugins.

use glam::DVec3;
use ptlab::bsdf::Bsdf;
use ptlab::emitter::Emitter;
use ptlab::scene::spectrum::{Converted, Place, Spectrum};
use ptlab::texture::Texture;
use serde_json::Value;
use std::path::Path;

/// A fresh scratch folder (removed first if a previous run left it).
fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-spectra-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cases() -> Vec<Value> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/spectra/mitsuba-rgb.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(doc["mitsuba_version"], "3.9.1");
    doc["cases"].as_array().unwrap().clone()
}

fn place(c: &Value) -> Place {
    match c["place"].as_str().unwrap() {
        "reflectance" => Place::Reflectance,
        "unbounded" => Place::Unbounded,
        "emitter" => Place::Emitter,
        p => panic!("unknown place {p}"),
    }
}

fn spectrum(c: &Value) -> Spectrum {
    match (c.get("value"), c.get("spd")) {
        (Some(v), _) => Spectrum::parse(v.as_str().unwrap()).unwrap(),
        (None, Some(t)) => Spectrum::parse_spd(t.as_str().unwrap()).unwrap(),
        _ => panic!("case without a spectrum"),
    }
}

fn expected(c: &Value) -> DVec3 {
    let v: Vec<f64> = c["rgb"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    DVec3::new(v[0], v[1], v[2])
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).abs().cmple(1e-4 * b.abs().max(DVec3::ONE)).all()
}

/// Every case, every place: ptlab's conversion equals Mitsuba's RGB value (a uniform
/// value outside emitters stays a uniform scalar, as Mitsuba's `uniform` texture).
#[test]
fn conversion_matches_mitsuba() {
    let cases = cases();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut bad = Vec::new();
    for c in &cases {
        let got = match spectrum(c).convert(place(c)).0 {
            Converted::Rgb(v) => v,
            Converted::Uniform(v) => DVec3::splat(v),
        };
        let want = expected(c);
        if !close(got, want) {
            bad.push(format!(
                "{} {}: ptlab {got} Mitsuba {want}",
                c["place"],
                c.get("value")
                    .or(c.get("spd_name"))
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .chars()
                    .take(50)
                    .collect::<String>()
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "{} of {} differ:\n{}",
        bad.len(),
        cases.len(),
        bad.join("\n")
    );
}

/// The cases exercise every clamping branch: some reflectances clamp at 1, some emitters
/// exceed 1 unclamped, so the match above is not vacuous.
#[test]
fn cases_cover_clamping() {
    let cases = cases();
    let refl_at_one = cases
        .iter()
        .filter(|c| place(c) == Place::Reflectance && expected(c).max_element() == 1.0)
        .count();
    let bright = cases
        .iter()
        .filter(|c| place(c) != Place::Reflectance && expected(c).max_element() > 1.5)
        .count();
    let clamped_zero = cases
        .iter()
        .filter(|c| spectrum(c).convert(place(c)).1 && expected(c).min_element() == 0.0)
        .count();
    assert!(
        refl_at_one >= 3 && bright >= 3 && clamped_zero >= 1,
        "{refl_at_one} {bright} {clamped_zero}"
    );
}

/// End to end through the loader: a diffuse reflectance list, a conductor's `eta`/`k` from
/// `.spd` files (resolved like Mitsuba, next to the scene file) and an area emitter's list
/// reach the plugins with Mitsuba's values.
#[test]
fn loader_converts_spectra_by_place() {
    let cases = cases();
    let find = |place: &str, key: &str, val: &str| {
        expected(
            cases
                .iter()
                .find(|c| c["place"] == place && c.get(key).and_then(|v| v.as_str()) == Some(val))
                .unwrap_or_else(|| panic!("no case {place} {val}")),
        )
    };
    let spd = |name: &str| {
        cases
            .iter()
            .find(|c| c.get("spd_name").and_then(|v| v.as_str()) == Some(name))
            .unwrap()["spd"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let dir = scratch("loader");
    std::fs::create_dir(dir.join("spectra")).unwrap();
    std::fs::write(dir.join("spectra/Au.eta.spd"), spd("Au.eta.spd")).unwrap();
    std::fs::write(dir.join("spectra/Au.k.spd"), spd("Au.k.spd")).unwrap();
    let refl = "400:0.04, 500:0.5, 600:0.9, 700:0.2";
    let refl = cases
        .iter()
        .find_map(|c| c["value"].as_str().filter(|v| v.len() > 40))
        .unwrap_or(refl);
    let rad = "400:0, 500:8, 600:15.6, 700:18.4";
    let xml = format!(
        r#"<scene version="3.0.0">
  <path value="spectra"/>
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
  <shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" value="{refl}"/></bsdf></shape>
  <shape type="sphere"><point name="center" value="3,0,0"/><bsdf type="conductor"><spectrum name="eta" filename="Au.eta.spd"/><spectrum name="k" filename="Au.k.spd"/></bsdf></shape>
  <shape type="rectangle"><emitter type="area"><spectrum name="radiance" value="{rad}"/></emitter></shape>
</scene>"#
    );
    let desc = ptlab::scene::mitsuba::load_str(&xml, &dir, &[]).unwrap();
    let f = |v: glam::Vec3| v.as_dvec3();
    let mut seen = 0;
    for b in &desc.bsdfs {
        match b {
            // The emitter's rectangle has a BSDF of its own (Mitsuba's default diffuse).
            Bsdf::Diffuse {
                reflectance: Texture::Constant(c),
            } if close(f(*c), find("reflectance", "value", refl)) => seen += 1,
            Bsdf::Conductor { eta, k, .. } => {
                assert!(
                    close(f(*eta), find("unbounded", "spd_name", "Au.eta.spd")),
                    "{eta}"
                );
                assert!(
                    close(f(*k), find("unbounded", "spd_name", "Au.k.spd")),
                    "{k}"
                );
                seen += 1;
            }
            _ => {}
        }
    }
    for e in &desc.emitters {
        if let Emitter::Area { radiance, .. } = e {
            assert!(
                close(f(*radiance), find("emitter", "value", rad)),
                "{radiance}"
            );
            seen += 1;
        }
    }
    assert_eq!(seen, 3);
}

/// Bad spectra are `file:line` errors saying what was expected.
#[test]
fn bad_spectra_are_clear_errors() {
    let dir = scratch("bad");
    std::fs::write(dir.join("bad.spd"), "# header\n400 0.5\n500 0.5 7\n").unwrap();
    let load = |s: &str| {
        let xml = format!(
            "<scene version=\"3.0.0\">\n<shape type=\"sphere\"><bsdf type=\"diffuse\">\n{s}\n</bsdf></shape></scene>"
        );
        ptlab::scene::mitsuba::load_str(&xml, &dir, &[])
            .unwrap_err()
            .to_string()
    };
    let e = load(r#"<spectrum name="reflectance" value="500:0.5, 400:0.2"/>"#);
    assert!(e.contains(":3:") && e.contains("increasing order"), "{e}");
    let e = load(r#"<spectrum name="reflectance" filename="bad.spd"/>"#);
    assert!(e.contains("bad.spd:3") && e.contains("two numbers"), "{e}");
    let e = load(r#"<spectrum name="reflectance" filename="missing.spd"/>"#);
    assert!(e.contains("not found"), "{e}");
    let e = load(r#"<spectrum name="reflectance" value="0.5" filename="bad.spd"/>"#);
    assert!(e.contains("not both"), "{e}");
}
