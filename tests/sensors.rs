//! Mitsuba's `orthographic` sensor: parallel rays along the view axis from a camera-space
//! rectangle `[−1, 1] × [−1/a, 1/a]` that `to_world` scales and places.

mod common;

use ptlab::sampler::Independent;
use ptlab::scene::{self, Scene};
use std::path::Path;

fn scene(sensor_transform: &str, res: (u32, u32)) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
            <integrator type="path"><integer name="max_depth" value="1"/></integrator>
            <sensor type="orthographic">
                <transform name="to_world">{sensor_transform}</transform>
                <film type="hdrfilm"><integer name="width" value="{}"/><integer name="height" value="{}"/>
                    <rfilter type="box"/></film>
            </sensor>
            <shape type="rectangle">
                <emitter type="area"><rgb name="radiance" value="1"/></emitter>
            </shape>
        </scene>"#,
        res.0, res.1
    );
    Scene::build(scene::load_str(&xml, Path::new("."), &[]).unwrap()).unwrap()
}

/// A 2 × 2 emitting square seen head-on by an orthographic camera scaled by 2 (a 4 × 4
/// view, 4 × 2 on a 2:1 film): it covers exactly the middle half of the columns (and all
/// rows on the 2:1 film), whatever the distance — parallel projection has no perspective
/// shrinking.
#[test]
fn orthographic_projection_covers_the_analytic_footprint() {
    for dist in [2.0, 50.0] {
        let s = scene(
            &format!(
                r#"<scale value="2"/><lookat origin="0, 0, {dist}" target="0, 0, 0" up="0, 1, 0"/>"#
            ),
            (32, 32),
        );
        let film = common::render(&s, &Independent::new(1), 4, 1);
        let px = |x: u32, y: u32| film.pixel(x, y).mean()[0];
        for y in 0..32 {
            for x in 0..32 {
                let inside = (8..24).contains(&x) && (8..24).contains(&y);
                assert_eq!(
                    px(x, y),
                    if inside { 1.0 } else { 0.0 },
                    "({x}, {y}) at distance {dist}"
                );
            }
        }
        let s = scene(
            &format!(
                r#"<scale value="2"/><lookat origin="0, 0, {dist}" target="0, 0, 0" up="0, 1, 0"/>"#
            ),
            (32, 16),
        );
        let film = common::render(&s, &Independent::new(1), 4, 1);
        for y in 0..16 {
            for x in 0..32 {
                let v = film.pixel(x, y).mean()[0];
                assert_eq!(
                    v,
                    if (8..24).contains(&x) { 1.0 } else { 0.0 },
                    "2:1 ({x}, {y})"
                );
            }
        }
    }
}

/// A field of view is not an orthographic parameter (Mitsuba rejects it as unused).
#[test]
fn orthographic_rejects_fov() {
    let xml = r#"<scene version="3.0.0"><sensor type="orthographic"><float name="fov" value="30"/></sensor><shape type="sphere"/></scene>"#;
    let e = scene::load_str(xml, Path::new("."), &[])
        .expect_err("fov")
        .to_string();
    assert!(e.contains("fov"), "{e}");
}
