//! Mitsuba's `mesh_attribute` texture (`src/textures/mesh_attribute.cpp`) over PLY
//! attributes grouped as `find_other_fields` (`src/shapes/ply.h`) does: `vertex_*`
//! values interpolated with the hit's barycentrics, `face_*` constant per face (repeated
//! over a fan-triangulated polygon), integer colours normalised and sRGB-decoded, `scale`
//! applied; and the load-time errors for names and missing attributes.

use ptlab::math::{Ray, Vec3};
use ptlab::scene::{self, Scene};
use std::path::PathBuf;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-mesh-attr-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A unit quad in z = 0 as one polygon (vertices at (0,0), (1,0), (1,1), (0,1)) with a
/// float vertex colour (`color_0..2`), a uchar face colour (`red green blue`), a 1-channel
/// vertex weight (`w_x`), and fields Mitsuba skips (`flags`: no postfix; `q_y`: a
/// sequence must start at x/r/0/1).
const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\n\
property float x\nproperty float y\nproperty float z\n\
property float color_0\nproperty float color_1\nproperty float color_2\n\
property float w_x\nproperty uchar flags\nproperty float q_y\n\
element face 1\nproperty list uchar int vertex_indices\n\
property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n\
0 0 0  1 0 0  0.0 7 9\n1 0 0  0 1 0  1.0 7 9\n1 1 0  0 0 1  2.0 7 9\n0 1 0  1 1 1  3.0 7 9\n\
4 0 1 2 3  255 128 0\n";

fn scene(texture: &str) -> ptlab::Result<Scene> {
    // One file per call: the tests run in parallel.
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let d = dir().join(
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            .to_string(),
    );
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("quad.ply"), PLY).unwrap();
    let xml = format!(
        r#"<scene version="3.0.0">
            <sensor type="perspective">
                <transform name="to_world"><lookat origin="0.5, 0.5, 3" target="0.5, 0.5, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
            </sensor>
            <shape type="ply"><string name="filename" value="quad.ply"/>
                <bsdf type="diffuse">{texture}</bsdf>
            </shape>
        </scene>"#
    );
    let desc = scene::load_str(&xml, &d, &[])?;
    Scene::build(desc)
}

fn attr_tex(name: &str, scale: f32) -> String {
    format!(
        r#"<texture type="mesh_attribute" name="reflectance"><string name="name" value="{name}"/><float name="scale" value="{scale}"/></texture>"#
    )
}

/// The BSDF's reflectance seen at (x, y) on the quad.
fn reflectance(s: &Scene, x: f32, y: f32) -> Vec3 {
    let h = s
        .intersect(&Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z, f32::INFINITY))
        .expect("hits the quad");
    let sp = h.shading_point();
    // A diffuse BSDF's value at normal incidence is reflectance / π.
    s.bsdf(h.bsdf).eval(sp, Vec3::Z, Vec3::Z) * std::f32::consts::PI
}

#[test]
fn ply_attributes_are_grouped_as_mitsuba() {
    let s = scene(&attr_tex("vertex_color", 1.0)).unwrap();
    let m = &s.desc.meshes[0];
    let mut names: Vec<(&str, u32)> = m
        .attributes
        .iter()
        .map(|a| (a.name.as_str(), a.dim))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [("face_color", 3), ("vertex_color", 3), ("vertex_w", 1)]
    );
    // The uchar face colour: 255 → 1, 128 → sRGB-decoded 128/255, 0 → 0, on both triangles.
    let f = m
        .attributes
        .iter()
        .find(|a| a.name == "face_color")
        .unwrap();
    let mid = ptlab::texture::bitmap::srgb_to_linear(128.0 / 255.0);
    assert_eq!(f.data, vec![1.0, mid, 0.0, 1.0, mid, 0.0]);
}

/// Vertex colours interpolate barycentrically: at a point of triangle (v0, v1, v2) with
/// barycentrics (b0, b1, b2) the colour is Σ bᵢ cᵢ; `scale` multiplies it.
#[test]
fn vertex_attribute_interpolates_and_scales() {
    let s = scene(&attr_tex("vertex_color", 0.5)).unwrap();
    // Point (0.75, 0.25) lies in triangle (v0, v1, v2) = ((0,0), (1,0), (1,1)):
    // p = b0 v0 + b1 v1 + b2 v2 → b2 = y = 0.25, b1 = x − y = 0.5, b0 = 0.25.
    let c = reflectance(&s, 0.75, 0.25);
    let want = (Vec3::new(1.0, 0.0, 0.0) * 0.25
        + Vec3::new(0.0, 1.0, 0.0) * 0.5
        + Vec3::new(0.0, 0.0, 1.0) * 0.25)
        * 0.5;
    assert!((c - want).abs().max_element() < 1e-5, "{c} vs {want}");
    // Second triangle (v0, v2, v3) at (0.25, 0.75): b2 (v3) = 0.5, b1 (v2) = 0.25, b0 = 0.25.
    let c = reflectance(&s, 0.25, 0.75);
    let want =
        (Vec3::new(1.0, 0.0, 0.0) * 0.25 + Vec3::new(0.0, 0.0, 1.0) * 0.25 + Vec3::ONE * 0.5) * 0.5;
    assert!((c - want).abs().max_element() < 1e-5, "{c} vs {want}");
    // A 1-channel attribute is grey: w = 0·b0 + 1·b1 + 2·b2 at (0.75, 0.25) = 1.0.
    let s = scene(&attr_tex("vertex_w", 0.25)).unwrap();
    let c = reflectance(&s, 0.75, 0.25);
    assert!((c - Vec3::splat(0.25)).abs().max_element() < 1e-5, "{c}");
}

/// Face colours are constant over the polygon, on both of its triangles.
#[test]
fn face_attribute_is_constant_per_face() {
    let s = scene(&attr_tex("face_color", 1.0)).unwrap();
    let mid = ptlab::texture::bitmap::srgb_to_linear(128.0 / 255.0);
    for (x, y) in [(0.9, 0.1), (0.1, 0.9), (0.5, 0.45)] {
        let c = reflectance(&s, x, y);
        assert!(
            (c - Vec3::new(1.0, mid, 0.0)).abs().max_element() < 1e-6,
            "{c}"
        );
    }
}

/// Bad names and missing attributes are load errors naming the attribute.
#[test]
fn bad_names_and_missing_attributes_are_errors() {
    let e = scene(&attr_tex("color", 1.0)).err().unwrap().to_string();
    assert!(
        e.contains("must start with either \"vertex_\" or \"face_\""),
        "{e}"
    );
    let e = scene(&attr_tex("vertex_normal", 1.0))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("vertex_normal") && e.contains("vertex_color"),
        "{e}"
    );
}
