//! Every sampler renders every data scene through the same kernel, and each is unbiased:
//! the image mean of a small render agrees with the Mitsuba reference's image mean (the box
//! filter makes the image mean independent of resolution).

use ptlab::film::{Film, exr_io};
use ptlab::sampler::registry::{SamplerConfig, build};
use ptlab::scene::{self, Scene};
use ptlab::sched::{DynamicRows, NoProgress, RenderJob, Scheduler};
use std::path::PathBuf;

const CONFIGS: &[(&str, Option<&str>, Option<&str>)] = &[
    ("independent", None, None),
    ("sobol", Some("owen"), Some("shuffle")),
    ("sobol", Some("xor"), Some("shuffle")),
    ("sobol", Some("cp"), Some("shuffle")),
    ("sobol", Some("owen"), Some("zsobol")),
    ("burley", None, None),
    ("stratified", None, None),
    ("halton", Some("owen"), None),
];

fn image_mean(film: &Film) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in &film.pixels {
        let v = p.mean();
        for c in 0..3 {
            m[c] += v[c] / film.pixels.len() as f64;
        }
    }
    m
}

fn check(name: &str, spp: u32, tolerance: f64) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let xml = root.join(format!("data/scenes/{name}/scene.xml"));
    if !xml.with_file_name("scene.xml").exists()
        || (name == "large-mesh" && !xml.with_file_name("meshes/terrain.ply").exists())
    {
        return;
    }
    let reference = exr_io::read_rgb(&root.join(format!("data/references/{name}.exr"))).unwrap();
    let mut want = [0.0f64; 3];
    for p in &reference.pixels {
        for c in 0..3 {
            want[c] += p[c] as f64 / reference.pixels.len() as f64;
        }
    }
    let res = 32u32;
    let desc = scene::load(&xml, &[("res".into(), res.to_string())]).unwrap();
    let scene = Scene::build(desc).unwrap();
    for (sampler, randomize, decorrelation) in CONFIGS {
        let cfg = SamplerConfig {
            name: sampler.to_string(),
            randomize: randomize.map(String::from),
            decorrelation: decorrelation.map(String::from),
            seed: 3,
            spp: spp as u64,
            resolution: (*decorrelation == Some("zsobol")).then_some([res, res]),
            ..SamplerConfig::default()
        };
        let s = build(&cfg).unwrap();
        let mut film = Film::new(res, res);
        let job = RenderJob {
            scene: &scene,
            sampler: &s,
            samples: 0..spp,
            threads: 2,
            progress: &NoProgress,
            camera: None,
            pool: None,
            cancel: None,
            finish: None,
        };
        DynamicRows::default().render(&job, &mut film).unwrap();
        assert_eq!(film.dropped(), 0);
        let got = image_mean(&film);
        for c in 0..3 {
            let rel = (got[c] - want[c]) / want[c];
            assert!(
                rel.abs() < tolerance,
                "{name} with {}: channel {c} mean {:.5} vs reference {:.5} ({:+.2} %)",
                s.describe(),
                got[c],
                want[c],
                100.0 * rel
            );
        }
    }
}

#[test]
fn every_sampler_renders_cornell_box_unbiased() {
    check("cornell-box", 64, 0.03);
}

#[test]
fn every_sampler_renders_hdri_studio_unbiased() {
    check("hdri-studio", 64, 0.03);
}

#[test]
fn every_sampler_renders_glossy_plates_unbiased() {
    // Tiny bright lights in near-mirrors: at 32² × 256 spp the red channel's image mean
    // still has ≈ 5 % standard error (measured over seeds), so the bound is 3σ.
    check("glossy-plates", 256, 0.15);
}

#[test]
fn every_sampler_renders_large_mesh_unbiased() {
    check("large-mesh", 16, 0.03);
}
