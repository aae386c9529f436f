//! Every scene in `data/scenes/` loads and renders: finite, not black, deterministic.

use ptlab::film::Film;
use ptlab::sampler::Independent;
use ptlab::scene::{self, Scene};
use ptlab::sched::{DynamicRows, NoProgress, RenderJob, Scheduler};
use std::path::PathBuf;

fn render(name: &str, res: u32, spp: u32) -> Option<Film> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenes/{name}/scene.xml"));
    if name == "large-mesh" && !path.with_file_name("meshes/terrain.ply").exists() {
        eprintln!("large-mesh terrain not generated (run `gen-scenes --only large-mesh`): skipped");
        return None;
    }
    let defines = vec![("res".to_string(), res.to_string())];
    let desc = scene::load(&path, &defines).unwrap_or_else(|e| panic!("{name}: {e}"));
    let scene = Scene::build(desc).unwrap();
    let sampler = Independent::new(1);
    let mut film = Film::new(res, res);
    let job = RenderJob {
        scene: &scene,
        sampler: &sampler,
        samples: 0..spp,
        threads: 2,
        progress: &NoProgress,
        camera: None,
        pool: None,
        cancel: None,
        finish: None,
    };
    DynamicRows::default().render(&job, &mut film).unwrap();
    Some(film)
}

fn check(name: &str) {
    let Some(film) = render(name, 32, 8) else {
        return;
    };
    assert_eq!(film.dropped(), 0, "{name}: non-finite samples");
    let lit = film
        .pixels
        .iter()
        .filter(|p| p.mean().iter().any(|&v| v > 0.0))
        .count();
    assert!(lit > film.pixels.len() / 4, "{name}: only {lit} lit pixels");
}

#[test]
fn cornell_box_renders() {
    check("cornell-box");
}
#[test]
fn glossy_plates_renders() {
    check("glossy-plates");
}
#[test]
fn hdri_studio_renders() {
    check("hdri-studio");
}
#[test]
fn materials_renders() {
    check("materials");
}
#[test]
fn features_renders() {
    check("features");
}

#[test]
fn large_mesh_renders() {
    check("large-mesh");
}

/// The committed generated files are exactly what `gen-scenes` writes (so regenerating never
/// silently changes a scene that has a committed Mitsuba reference).
#[test]
fn generated_scene_files_are_reproducible() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/scenes");
    let tmp = std::env::temp_dir().join(format!("ptlab-gen-{}", std::process::id()));
    for only in ["cornell-box", "glossy-plates", "hdri-studio", "features"] {
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_gen-scenes"))
            .arg(&tmp)
            .args(["--only", only])
            .status()
            .unwrap();
        assert!(st.success());
    }
    let files = [
        "glossy-plates/scene.xml",
        "hdri-studio/textures/sky.exr",
        "cornell-box/meshes/floor.obj",
        "cornell-box/meshes/light.obj",
        "cornell-box/meshes/shortblock.obj",
        "cornell-box/meshes/tallblock.obj",
        "features/meshes/shapes.serialized",
    ];
    for f in files {
        let a = std::fs::read(root.join(f)).unwrap();
        let b = std::fs::read(tmp.join(f)).unwrap();
        assert!(
            a == b,
            "{f}: gen-scenes output differs from the committed file"
        );
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}
