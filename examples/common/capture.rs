//! The set-up the `wide` harnesses share (`wide_simd`, `wide_packet`): SCENE loaded at RES
//! with `max_depth` 8, built with `--accel wide`, rendered once single-threaded with the
//! independent sampler at SPP while `kernel::capture` records every ray (as the `rays`
//! experiment does). Included by `#[path]`; not an example of its own.

use ptlab::accel::Backend;
use ptlab::film::{PixelAccum, Rect};
use ptlab::kernel::KernelStats;
use ptlab::kernel::capture::{CapturedRay, RayCapture, render_rect_captured};
use ptlab::math::Vec3;
use ptlab::sampler::{SamplerConfig, build};
use ptlab::scene::{Scene, load};
use std::path::Path;

/// The built scene, its triangles (world space, for rebuilding an `Accel`), and the
/// captured rays in trace order.
pub fn capture(scene: &str, res: &str, spp: u32) -> (Scene, Vec<[Vec3; 3]>, Vec<CapturedRay>) {
    let defines = [
        ("res".to_string(), res.to_string()),
        ("max_depth".to_string(), "8".to_string()),
    ];
    let desc = load(Path::new(scene), &defines).unwrap();
    let triangles: Vec<_> = desc
        .meshes
        .iter()
        .flat_map(|m| m.indices.iter().map(|t| t.map(|i| m.positions[i as usize])))
        .collect();
    let sc = Scene::build_with(desc, Backend::Wide).unwrap();
    let sampler = build(&SamplerConfig::named("independent")).unwrap();
    let cam = sc.camera();
    let rect = Rect::new(0, 0, cam.width, cam.height);
    let mut film = vec![PixelAccum::default(); rect.area() as usize];
    let mut cap = RayCapture::new(usize::MAX);
    let mut stats = KernelStats::default();
    render_rect_captured(&sc, &sampler, rect, 0..spp, &mut film, &mut stats, &mut cap);
    (sc, triangles, cap.rays)
}
