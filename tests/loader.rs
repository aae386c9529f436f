//! Integration tests of the Mitsuba 3 scene loader: small scene files written to temporary
//! folders, every supported plugin and attribute, and one bad input per error kind (each
//! message must name the file and the line, and nothing may panic).

use ptlab::bsdf::{Bsdf, MicrofacetKind};
use ptlab::emitter::{AreaShape, Emitter};
use ptlab::math::{Mat4, Vec2, Vec3};
use ptlab::scene::{self, Filter, SceneDesc};
use ptlab::texture::Texture;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh, empty folder under the system temp dir.
fn tmpdir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("ptlab-loader-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, contents).unwrap();
    p
}

/// A sensor block every test scene can use (box filter, 32×16).
const SENSOR: &str = r#"<sensor type="perspective">
        <float name="fov" value="45"/>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="16"/>
            <rfilter type="box"/>
        </film>
    </sensor>"#;

fn scene_xml(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n    {SENSOR}\n{body}\n</scene>\n")
}

fn load_in(dir: &Path, xml: &str, defines: &[(&str, &str)]) -> ptlab::Result<SceneDesc> {
    let p = write(dir, "scene.xml", xml);
    let d: Vec<(String, String)> = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    scene::load(&p, &d)
}

fn ok(dir: &Path, body: &str) -> SceneDesc {
    let xml = scene_xml(body);
    load_in(dir, &xml, &[]).unwrap_or_else(|e| panic!("{e}\n{xml}"))
}

/// 1-based line of the first line containing `needle`.
fn line_of(xml: &str, needle: &str) -> usize {
    xml.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle} not in xml"))
        + 1
}

/// Loads a scene that must fail; checks the message names `scene.xml` at the line holding
/// `at`, and contains every string of `parts`.
fn fails(dir: &Path, body: &str, at: &str, parts: &[&str]) -> String {
    let xml = scene_xml(body);
    let e = load_in(dir, &xml, &[])
        .expect_err("the scene must not load")
        .to_string();
    let want = format!("scene.xml:{}:", line_of(&xml, at));
    assert!(e.contains(&want), "expected {want} in: {e}");
    for p in parts {
        assert!(e.contains(p), "expected {p:?} in: {e}");
    }
    e
}

const QUAD_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                        f 1/1 2/2 3/3 4/4\n";

fn approx(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-4
}

#[test]
fn every_plugin_and_attribute() {
    let dir = tmpdir("all");
    write(&dir, "meshes/quad.obj", QUAD_OBJ);
    write(
        &dir,
        "meshes/tri.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float u\nproperty float v\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n",
    );
    let xml = r#"<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
        <integer name="rr_depth" value="3"/>
        <boolean name="hide_emitters" value="true"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="0.5"/>
        <float name="far_clip" value="500"/>
        <float name="focus_distance" value="5"/>
        <transform name="to_world">
            <lookat origin="0, 0, -5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="16"/>
            <integer name="seed" value="3"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="32"/>
            <string name="pixel_format" value="rgba"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <texture type="checkerboard" id="checks">
        <rgb name="color0" value="0.1, 0.2, 0.3"/>
        <transform name="to_uv"><scale x="4" y="2"/></transform>
    </texture>
    <bsdf type="diffuse" id="checked">
        <ref name="reflectance" id="checks"/>
    </bsdf>
    <shape type="obj">
        <string name="filename" value="meshes/quad.obj"/>
        <boolean name="flip_tex_coords" value="false"/>
        <boolean name="face_normals" value="true"/>
        <ref id="checked"/>
    </shape>
    <shape type="ply">
        <string name="filename" value="meshes/tri.ply"/>
        <boolean name="flip_normals" value="true"/>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.25"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <bsdf type="twosided">
            <bsdf type="diffuse"/>
            <bsdf type="conductor"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <bsdf type="conductor">
            <rgb name="eta" value="0.2, 0.9, 1.1"/>
            <rgb name="k" value="3.9, 2.4, 1.6"/>
            <spectrum name="specular_reflectance" value="0.9"/>
        </bsdf>
    </shape>
    <shape type="disk">
        <bsdf type="roughconductor">
            <string name="distribution" value="GGX"/>
            <float name="alpha_u" value="0.05"/>
            <float name="alpha_v" value="0.3"/>
            <boolean name="sample_visible" value="false"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1" y="2" z="3"/>
        <float name="radius" value="0.5"/>
        <emitter type="area">
            <rgb name="radiance" value="10, 20, 30"/>
        </emitter>
    </shape>
    <shape type="rectangle">
        <emitter type="area"><spectrum name="radiance" value="5"/></emitter>
    </shape>
    <emitter type="point">
        <point name="position" value="1, 2, 3"/>
        <rgb name="intensity" value="100"/>
    </emitter>
    <emitter type="point">
        <transform name="to_world"><translate x="4"/></transform>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.5, 0.6, 0.7"/>
    </emitter>
</scene>
"#;
    let d = load_in(&dir, xml, &[]).unwrap_or_else(|e| panic!("{e}"));

    assert_eq!(d.integrator.max_depth, 8);
    assert_eq!(d.integrator.rr_depth, 3);
    assert!(d.integrator.hide_emitters);
    assert_eq!((d.film.width, d.film.height), (64, 32));
    assert_eq!((d.camera.width, d.camera.height), (64, 32));
    assert_eq!(d.sampler, "stratified");
    assert_eq!(d.spp, 16);
    let fx = 2.0 * ((15.0f64).to_radians().tan() * 2.0).atan().to_degrees();
    assert!((d.camera.fov_x_deg as f64 - fx).abs() < 1e-3);
    assert_eq!((d.camera.near_clip, d.camera.far_clip), (0.5, 500.0));
    assert!(approx(
        d.camera.to_world.transform_point3(Vec3::ZERO),
        Vec3::new(0.0, 0.0, -5.0)
    ));
    assert!(approx(
        d.camera.to_world.transform_vector3(Vec3::Z),
        Vec3::Z
    ));

    // obj: quad → 2 triangles, face normals → no vertex normals, uvs not flipped.
    let obj = &d.meshes[0];
    assert_eq!(obj.indices.len(), 2);
    assert!(obj.normals.is_empty());
    assert_eq!(obj.uvs[2], Vec2::new(1.0, 1.0));
    assert_eq!(obj.uvs[3], Vec2::new(0.0, 1.0));
    match &d.bsdfs[obj.bsdf as usize] {
        Bsdf::Diffuse {
            reflectance:
                Texture::Checkerboard {
                    color0,
                    color1,
                    to_uv,
                },
        } => {
            assert!(approx(*color0, Vec3::new(0.1, 0.2, 0.3)));
            assert!(approx(*color1, Vec3::splat(0.2)));
            assert!(approx(
                *to_uv * Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(4.0, 2.0, 1.0)
            ));
        }
        other => panic!("{other:?}"),
    }
    // ply: computed smooth normals (flat triangle → +Z), uvs as stored, flip flag.
    let ply = &d.meshes[1];
    assert!(ply.flip_normals);
    assert_eq!(ply.normals.len(), 3);
    assert!(approx(ply.normals[0], Vec3::Z));
    assert_eq!(ply.uvs[2], Vec2::new(0.0, 1.0));
    match &d.bsdfs[ply.bsdf as usize] {
        Bsdf::TwoSided { front, back } => {
            for side in [front, back] {
                match side.as_ref() {
                    Bsdf::Diffuse {
                        reflectance: Texture::Constant(c),
                    } => {
                        assert_eq!(*c, Vec3::splat(0.25))
                    }
                    other => panic!("{other:?}"),
                }
            }
        }
        other => panic!("{other:?}"),
    }
    // rectangle with two different sides: diffuse default 0.5 and conductor default mirror.
    match &d.bsdfs[d.meshes[2].bsdf as usize] {
        Bsdf::TwoSided { front, back } => {
            assert!(
                matches!(front.as_ref(), Bsdf::Diffuse { reflectance: Texture::Constant(c) } if *c == Vec3::splat(0.5))
            );
            assert!(
                matches!(back.as_ref(), Bsdf::Conductor { eta, k, .. } if *eta == Vec3::ZERO && *k == Vec3::ONE)
            );
        }
        other => panic!("{other:?}"),
    }
    // cube: 12 triangles with vertex normals.
    let cube = &d.meshes[3];
    assert_eq!(cube.indices.len(), 12);
    assert_eq!(cube.normals.len(), 24);
    match &d.bsdfs[cube.bsdf as usize] {
        Bsdf::Conductor {
            eta,
            k,
            specular_reflectance: Texture::Constant(s),
        } => {
            assert!(approx(*eta, Vec3::new(0.2, 0.9, 1.1)));
            assert!(approx(*k, Vec3::new(3.9, 2.4, 1.6)));
            assert!(approx(*s, Vec3::splat(0.9)));
        }
        other => panic!("{other:?}"),
    }
    // disk with an anisotropic GGX conductor.
    assert_eq!(d.meshes[4].indices.len(), 256);
    match &d.bsdfs[d.meshes[4].bsdf as usize] {
        Bsdf::RoughConductor {
            distribution,
            alpha_u,
            alpha_v,
            sample_visible,
            eta,
            k,
            ..
        } => {
            assert_eq!(*distribution, MicrofacetKind::Ggx);
            assert_eq!(
                (alpha_u.eval_1(Vec2::ZERO), alpha_v.eval_1(Vec2::ZERO)),
                (0.05, 0.3)
            );
            assert!(!sample_visible);
            assert_eq!((*eta, *k), (Vec3::ZERO, Vec3::ONE));
        }
        other => panic!("{other:?}"),
    }
    // sphere light: analytic, black default BSDF.
    assert_eq!(d.spheres.len(), 1);
    let s = d.spheres[0];
    assert!(approx(s.center, Vec3::new(1.0, 2.0, 3.0)) && (s.radius - 0.5).abs() < 1e-6);
    match &d.bsdfs[s.bsdf as usize] {
        Bsdf::Diffuse {
            reflectance: Texture::Constant(c),
        } => assert_eq!(*c, Vec3::ZERO),
        other => panic!("{other:?}"),
    }
    match &d.emitters[s.emitter.unwrap() as usize] {
        Emitter::Area {
            radiance,
            shape: AreaShape::Sphere { center, radius },
        } => {
            assert_eq!(*radiance, Vec3::new(10.0, 20.0, 30.0));
            assert!(approx(*center, s.center) && *radius == s.radius);
        }
        other => panic!("{other:?}"),
    }
    // rectangle light: a uniform spectrum radiance of 5 is, in Mitsuba's RGB variants,
    // 5 · xyz_to_srgb(1, 1, 1) (an equal-energy emitter is not sRGB white).
    let light = &d.meshes[5];
    match &d.emitters[light.emitter.unwrap() as usize] {
        Emitter::Area { radiance, .. } => assert!(
            (*radiance - 5.0 * Vec3::new(1.204794, 0.948291, 0.908916))
                .abs()
                .max_element()
                < 1e-5,
            "{radiance}"
        ),
        other => panic!("{other:?}"),
    }
    let points: Vec<_> = d
        .emitters
        .iter()
        .filter_map(|e| match e {
            Emitter::Point {
                position,
                intensity,
            } => Some((*position, *intensity)),
            _ => None,
        })
        .collect();
    assert_eq!(
        points,
        vec![
            (Vec3::new(1.0, 2.0, 3.0), Vec3::splat(100.0)),
            (Vec3::new(4.0, 0.0, 0.0), Vec3::ONE)
        ]
    );
    assert!(d.emitters.iter().any(
        |e| matches!(e, Emitter::Constant { radiance } if approx(*radiance, Vec3::new(0.5, 0.6, 0.7)))
    ));
    assert_eq!(d.emitters.len(), 5);
    assert_eq!(d.triangle_count(), 2 + 1 + 2 + 12 + 256 + 2);
}

#[test]
fn transforms_compose_like_mitsuba() {
    let dir = tmpdir("xf");
    // Each element left-multiplies: T = R · S · Tr.
    let d = ok(
        &dir,
        r#"<shape type="rectangle">
        <transform name="to_world">
            <translate x="1"/>
            <scale value="2"/>
            <rotate y="1" angle="90"/>
        </transform>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <matrix value="1 0 0 10  0 1 0 20  0 0 1 30  0 0 0 1"/>
            <translate value="1, 2, 3"/>
            <scale x="3"/>
        </transform>
    </shape>"#,
    );
    let hand = Mat4::from_rotation_y(90f32.to_radians())
        * Mat4::from_scale(Vec3::splat(2.0))
        * Mat4::from_translation(Vec3::X);
    let m = &d.meshes[0];
    for (p, local) in m
        .positions
        .iter()
        .zip([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    {
        let expected = hand.transform_point3(Vec3::new(local.0, local.1, 0.0));
        assert!(approx(*p, expected), "{p} vs {expected}");
    }
    // Corner (1, -1, 0): +x → (2, -1, 0); ×2 → (4, -2, 0); 90° about y → (0, -2, -4).
    assert!(approx(m.positions[1], Vec3::new(0.0, -2.0, -4.0)));
    // Second: scale x by 3 of (p + (11, 22, 33)): corner (-1, -1, 0) → (30, 21, 33).
    assert!(approx(
        d.meshes[1].positions[0],
        Vec3::new(30.0, 21.0, 33.0)
    ));
    // The normal of the rotated rectangle: +Z rotated 90° about y is +X.
    let [a, b, c] = m.indices[0].map(|i| m.positions[i as usize]);
    assert!(approx((b - a).cross(c - a).normalize(), Vec3::X));
}

#[test]
fn fov_axis_and_focal_length() {
    let dir = tmpdir("fov");
    let cam = |extra: &str| {
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective">{extra}
            <film type="hdrfilm"><integer name="width" value="200"/><integer name="height" value="100"/>
            <rfilter type="box"/></film></sensor></scene>"#
        )
    };
    let fov = |extra: &str| load_in(&dir, &cam(extra), &[]).unwrap().camera.fov_x_deg as f64;
    let y = 2.0 * ((20f64).to_radians().tan() * 2.0).atan().to_degrees();
    assert!((fov(r#"<float name="fov" value="40"/>"#) - 40.0).abs() < 1e-4);
    assert!(
        (fov(r#"<float name="fov" value="40"/><string name="fov_axis" value="x"/>"#) - 40.0).abs()
            < 1e-4
    );
    assert!(
        (fov(r#"<float name="fov" value="40"/><string name="fov_axis" value="y"/>"#) - y).abs()
            < 1e-3
    );
    assert!(
        (fov(r#"<float name="fov" value="40"/><string name="fov_axis" value="smaller"/>"#) - y)
            .abs()
            < 1e-3
    );
    assert!(
        (fov(r#"<float name="fov" value="40"/><string name="fov_axis" value="larger"/>"#) - 40.0)
            .abs()
            < 1e-4
    );
    // Diagonal: tan(fx/2) = tan(fd/2) / √(1 + 1/aspect²).
    let diag = 2.0
        * ((20f64).to_radians().tan() / (1.0f64 + 0.25).sqrt())
            .atan()
            .to_degrees();
    assert!(
        (fov(r#"<float name="fov" value="40"/><string name="fov_axis" value="diagonal"/>"#) - diag)
            .abs()
            < 1e-3
    );
    // Mitsuba's default is a 50 mm lens on 36×24 mm film, as a diagonal fov.
    let d50 = 2.0 * ((36f64.hypot(24.0) / 100.0).atan()).to_degrees();
    let fx50 = 2.0
        * ((d50 / 2.0).to_radians().tan() / 1.25f64.sqrt())
            .atan()
            .to_degrees();
    assert!((fov("") - fx50).abs() < 1e-3);
    assert!((fov(r#"<string name="focal_length" value="50mm"/>"#) - fx50).abs() < 1e-3);
    let e = load_in(
        &dir,
        &cam(r#"<float name="fov" value="40"/><string name="fov_axis" value="up"/>"#),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("scene.xml:1:") && e.contains("fov_axis \"up\""),
        "{e}"
    );
}

#[test]
fn defaults_and_define_overrides() {
    let dir = tmpdir("defs");
    let xml = r#"<scene version="3.0.0">
    <default name="spp" value="8"/>
    <default name="w" value="10"/>
    <default name="w2" value="20"/>
    <default name="depth" value="$w"/>
    <integrator type="path"><integer name="max_depth" value="$depth"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$w2"/>
            <integer name="height" value="$w"/>
            <rfilter type="box"/>
        </film>
    </sensor>
</scene>"#;
    let d = load_in(&dir, xml, &[]).unwrap();
    assert_eq!(
        (d.spp, d.film.width, d.film.height, d.integrator.max_depth),
        (8, 20, 10, 10)
    );
    let d2 = load_in(&dir, xml, &[("spp", "32"), ("w", "7")]).unwrap();
    assert_eq!(
        (
            d2.spp,
            d2.film.width,
            d2.film.height,
            d2.integrator.max_depth
        ),
        (32, 20, 7, 7)
    );
    assert_ne!(
        d.content_hash, d2.content_hash,
        "defines are part of the identity"
    );
    let d3 = load_in(&dir, xml, &[]).unwrap();
    assert_eq!(d.content_hash, d3.content_hash);
    // A -D for a name the file does not use is harmless (as in Mitsuba).
    load_in(&dir, xml, &[("unused", "1")]).unwrap();
}

#[test]
fn undefined_variable_is_an_error() {
    let dir = tmpdir("undef");
    fails(
        &dir,
        r#"    <integrator type="path"><integer name="max_depth" value="$maxdepth"/></integrator>"#,
        "$maxdepth",
        &["undefined parameter \"$maxdepth\""],
    );
}

#[test]
fn includes_resolve_like_mitsuba() {
    let dir = tmpdir("incl");
    write(&dir, "meshes/quad.obj", QUAD_OBJ);
    // The mesh path in an included fragment resolves against the scene's folder (Mitsuba's
    // file resolver); a nested include falls back to the including file's folder.
    write(
        &dir,
        "frag/shapes.xml",
        r#"<scene version="3.0.0">
    <include filename="bsdfs.xml"/>
    <shape type="obj"><string name="filename" value="meshes/quad.obj"/><ref id="red"/></shape>
</scene>"#,
    );
    write(
        &dir,
        "frag/bsdfs.xml",
        r#"<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>"#,
    );
    let d = ok(&dir, r#"    <include filename="frag/shapes.xml"/>"#);
    assert_eq!(d.meshes.len(), 1);
    match &d.bsdfs[d.meshes[0].bsdf as usize] {
        Bsdf::Diffuse {
            reflectance: Texture::Constant(c),
        } => {
            assert!(approx(*c, Vec3::new(0.8, 0.1, 0.1)))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn cyclic_include_is_an_error() {
    let dir = tmpdir("cycle");
    write(
        &dir,
        "a.xml",
        "<scene version=\"3.0.0\">\n  <include filename=\"b.xml\"/>\n</scene>\n",
    );
    write(
        &dir,
        "b.xml",
        "<scene version=\"3.0.0\">\n\n  <include filename=\"a.xml\"/>\n</scene>\n",
    );
    let e = fails(
        &dir,
        r#"    <include filename="a.xml"/>"#,
        "a.xml",
        &["cyclic <include>"],
    );
    // The message also names where the cycle closes: b.xml line 3.
    assert!(e.contains("b.xml:3:"), "{e}");
}

#[test]
fn ids_and_refs() {
    let dir = tmpdir("refs");
    let d = ok(
        &dir,
        r#"    <bsdf type="diffuse" id="white"/>
    <shape type="rectangle"><ref id="white"/></shape>
    <shape type="cube"><ref name="bsdf" id="white"/></shape>
    <emitter type="area" id="light"><rgb name="radiance" value="4"/></emitter>
    <shape type="disk"><ref id="light"/></shape>"#,
    );
    assert_eq!(
        d.meshes[0].bsdf, d.meshes[1].bsdf,
        "a referenced BSDF is shared"
    );
    assert_eq!(
        d.emitters.len(),
        1,
        "a top-level area emitter counts once, through its shape"
    );
    assert_eq!(d.meshes[2].emitter, Some(0));
    match &d.emitters[0] {
        Emitter::Area { radiance, .. } => assert_eq!(*radiance, Vec3::splat(4.0)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn missing_ref_id_is_an_error() {
    let dir = tmpdir("noref");
    fails(
        &dir,
        r#"    <bsdf type="diffuse" id="white"/>
    <shape type="rectangle"><ref id="whte"/></shape>"#,
        "whte",
        &["no object has id \"whte\"", "did you mean \"white\""],
    );
}

#[test]
fn misspelled_parameter_gets_a_suggestion() {
    let dir = tmpdir("typo");
    let e = fails(
        &dir,
        r#"    <shape type="rectangle">
        <bsdf type="roughconductor">
            <float name="alphaa" value="0.2"/>
        </bsdf>
    </shape>"#,
        "alphaa",
        &[r#"bsdf "roughconductor": unknown parameter "alphaa" (did you mean "alpha"?)"#],
    );
    assert!(!e.contains("panicked"));
}

#[test]
fn unknown_plugins_tags_and_attributes() {
    let dir = tmpdir("unknown");
    fails(
        &dir,
        r#"    <shape type="rectangle"><bsdf type="principled"/></shape>"#,
        "principled",
        &["unsupported bsdf plugin \"principled\""],
    );
    fails(
        &dir,
        r#"    <shape type="heightfield"/>"#,
        "heightfield",
        &["unsupported shape plugin"],
    );
    fails(
        &dir,
        r#"    <emitter type="sunsky"/>"#,
        "sunsky",
        &["unsupported emitter plugin \"sunsky\""],
    );
    // `projector` is supported; its required `irradiance` is checked.
    fails(
        &dir,
        r#"    <emitter type="projector"/>"#,
        "projector",
        &["projector: the parameter 'irradiance' has not been specified"],
    );
    fails(
        &dir,
        r#"    <integrator type="volpath"/>"#,
        "volpath",
        &["unsupported integrator plugin"],
    );
    fails(
        &dir,
        r#"    <shap type="obj"/>"#,
        "shap",
        &["unexpected tag <shap>", "did you mean \"shape\""],
    );
    fails(
        &dir,
        r#"    <medium type="homogeneous"/>"#,
        "medium",
        &["<medium type=\"homogeneous\"> is not supported"],
    );
    fails(
        &dir,
        r#"    <shape type="rectangle" idd="x"/>"#,
        "idd",
        &[
            "unexpected attribute \"idd\" in <shape>",
            "did you mean \"id\"",
        ],
    );
    fails(
        &dir,
        r#"    <shape type="rectangle"><float name="radius" value="1"/></shape>"#,
        "radius",
        &["shape \"rectangle\": unknown parameter \"radius\""],
    );
    fails(
        &dir,
        r#"    <shape type="rectangle"><texture type="checkerboard"/></shape>"#,
        "checkerboard",
        &["does not take a nested texture \"checkerboard\""],
    );
    fails(
        &dir,
        r#"    <shape type="sphere"><string name="radius" value="1"/></shape>"#,
        "radius",
        &["parameter \"radius\" must be a <float>, but a string was given"],
    );
    fails(
        &dir,
        r#"    <bsdf type="diffuse"><rgb name="reflectance" value="1.5, 0, 0"/></bsdf>"#,
        "reflectance",
        &["must be in the range [0, 1]"],
    );
}

#[test]
fn malformed_numbers_name_the_parameter_and_text() {
    let dir = tmpdir("num");
    fails(
        &dir,
        r#"    <shape type="sphere"><float name="radius" value="1.o"/></shape>"#,
        "1.o",
        &["radius", "\"1.o\""],
    );
    fails(
        &dir,
        r#"    <integrator type="path"><integer name="max_depth" value="8.5"/></integrator>"#,
        "8.5",
        &["max_depth", "\"8.5\""],
    );
    fails(
        &dir,
        r#"    <shape type="rectangle"><transform name="to_world"><translate value="1, two, 3"/></transform></shape>"#,
        "two",
        &["\"two\""],
    );
    // C-style numbers are fine.
    let d = ok(
        &dir,
        r#"    <shape type="sphere"><float name="radius" value=".5e1"/></shape>"#,
    );
    assert_eq!(d.spheres[0].radius, 5.0);
}

#[test]
fn missing_files_are_errors() {
    let dir = tmpdir("missing");
    fails(
        &dir,
        r#"    <shape type="obj"><string name="filename" value="nope.obj"/></shape>"#,
        "nope.obj",
        &["file \"nope.obj\" not found"],
    );
    fails(
        &dir,
        r#"    <include filename="nope.xml"/>"#,
        "nope.xml",
        &["not found"],
    );
    let e = scene::load(&dir.join("absent.xml"), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.xml"), "{e}");
    fails(
        &dir,
        r#"    <shape type="rectangle"><bsdf type="diffuse">
        <texture type="bitmap" name="reflectance"><string name="filename" value="nope.png"/></texture>
    </bsdf></shape>"#,
        "nope.png",
        &["texture \"bitmap\"", "not found"],
    );
}

#[test]
fn bitmap_and_envmap_go_through_their_loaders() {
    let dir = tmpdir("bitmap");
    write(&dir, "tex.png", b"not really a png");
    write(&dir, "env.exr", b"not really an exr");
    // The loaders decide; until they exist (or for bad files) their error is reported at the
    // plugin's line.
    let xml = scene_xml(
        r#"    <shape type="rectangle"><bsdf type="diffuse">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="tex.png"/>
            <string name="filter_type" value="nearest"/>
            <string name="wrap_mode" value="clamp"/>
            <boolean name="raw" value="true"/>
        </texture>
    </bsdf></shape>"#,
    );
    match load_in(&dir, &xml, &[]) {
        Ok(d) => assert!(matches!(
            &d.bsdfs[0],
            Bsdf::Diffuse {
                reflectance: Texture::Bitmap(_)
            }
        )),
        Err(e) => {
            let e = e.to_string();
            let want = format!("scene.xml:{}:", line_of(&xml, "type=\"bitmap\""));
            assert!(e.contains(&want) && e.contains("tex.png"), "{e}");
        }
    }
    let xml = scene_xml(
        r#"    <emitter type="envmap"><string name="filename" value="env.exr"/></emitter>"#,
    );
    let e = load_in(&dir, &xml, &[])
        .expect_err("not an EXR")
        .to_string();
    assert!(
        e.contains(&format!("scene.xml:{}:", line_of(&xml, "envmap"))) && e.contains("env.exr"),
        "{e}"
    );
}

#[test]
fn mesh_errors_name_scene_and_mesh_lines() {
    let dir = tmpdir("mesherr");
    write(&dir, "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n");
    let e = fails(
        &dir,
        r#"    <shape type="obj"><string name="filename" value="bad.obj"/></shape>"#,
        "bad.obj",
        &["shape \"obj\""],
    );
    assert!(e.contains("bad.obj:4:") && e.contains("vertex 5"), "{e}");

    // Truncated binary PLY.
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
        property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        ply.extend(v.to_le_bytes());
    }
    ply.push(3);
    ply.extend(0i32.to_le_bytes());
    ply.extend(1i32.to_le_bytes());
    write(&dir, "trunc.ply", &ply);
    fails(
        &dir,
        r#"    <shape type="ply"><string name="filename" value="trunc.ply"/></shape>"#,
        "trunc.ply",
        &["trunc.ply", "truncated"],
    );
    // The same file, complete, loads.
    ply.extend(2i32.to_le_bytes());
    write(&dir, "full.ply", &ply);
    let d = ok(
        &dir,
        r#"    <shape type="ply"><string name="filename" value="full.ply"/></shape>"#,
    );
    assert_eq!(d.meshes[0].indices, vec![[0, 1, 2]]);
    assert_eq!(d.meshes[0].normals.len(), 3, "smooth normals are computed");
}

#[test]
fn ply_binary_with_normals_and_uvs_big_endian() {
    let dir = tmpdir("plybe");
    let mut ply = b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n\
        property float texture_u\nproperty float texture_v\n\
        element face 1\nproperty list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for (x, y) in [(0f32, 0f32), (1., 0.), (1., 1.), (0., 1.)] {
        for v in [x, y, 0.0, 0.0, 0.0, 2.0, x, y] {
            ply.extend(v.to_be_bytes());
        }
    }
    ply.push(4);
    for i in [0u32, 1, 2, 3] {
        ply.extend(i.to_be_bytes());
    }
    write(&dir, "quad.ply", &ply);
    let d = ok(
        &dir,
        r#"    <shape type="ply">
        <string name="filename" value="quad.ply"/>
        <transform name="to_world"><scale x="2"/></transform>
    </shape>"#,
    );
    let m = &d.meshes[0];
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions[2], Vec3::new(2.0, 1.0, 0.0));
    assert_eq!(
        m.normals[0],
        Vec3::Z,
        "file normals are transformed and normalised"
    );
    assert_eq!(m.uvs[2], Vec2::new(1.0, 1.0), "PLY uvs are not flipped");
}

#[test]
fn obj_negative_indices_quads_and_flipped_uvs() {
    let dir = tmpdir("objneg");
    write(
        &dir,
        "neg.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0.25\nvn 0 0 3\nf -4/-1/-1 -3/-1/-1 -2/-1/-1 -1/-1/-1\n",
    );
    let d = ok(
        &dir,
        r#"    <shape type="obj"><string name="filename" value="neg.obj"/></shape>"#,
    );
    let m = &d.meshes[0];
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(
        m.uvs[0],
        Vec2::new(0.0, 0.75),
        "OBJ v is flipped by default"
    );
    assert_eq!(m.normals[0], Vec3::Z);
}

#[test]
fn spectra_are_converted_or_rejected() {
    let dir = tmpdir("spectrum");
    let d = ok(
        &dir,
        r#"    <bsdf type="diffuse" id="b"><spectrum name="reflectance" value="0.3"/></bsdf>"#,
    );
    assert!(
        matches!(&d.bsdfs[0], Bsdf::Diffuse { reflectance: Texture::Constant(c) } if *c == Vec3::splat(0.3))
    );
    // A wavelength list is integrated like Mitsuba (tests/spectra.rs holds the values).
    let d = ok(
        &dir,
        r#"    <bsdf type="diffuse" id="b"><spectrum name="reflectance" value="400:0.5, 700:0.5"/></bsdf>"#,
    );
    assert!(
        matches!(&d.bsdfs[0], Bsdf::Diffuse { reflectance: Texture::Constant(c) } if (*c - Vec3::new(0.497671, 0.499878, 0.497455)).abs().max_element() < 1e-5),
        "{:?}",
        d.bsdfs[0]
    );
    fails(
        &dir,
        r#"    <bsdf type="diffuse"><spectrum name="reflectance" value="400:0.1, x:0.5"/></bsdf>"#,
        "400:0.1",
        &["could not parse wavelength:value pair \"x:0.5\""],
    );
    fails(
        &dir,
        r#"    <bsdf type="diffuse"><spectrum name="reflectance" type="blackbody"/></bsdf>"#,
        "blackbody",
        &["not supported"],
    );
}

#[test]
fn film_filter_and_integrator_checks() {
    let dir = tmpdir("film");
    let sensor = |film: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n<film type=\"hdrfilm\">\n{film}\n</film>\n</sensor>\n</scene>\n"
        )
    };
    // `src/render/film.cpp`: an hdrfilm without <rfilter> gets Mitsuba's default gaussian.
    let d = load_in(&dir, &sensor(""), &[]).unwrap();
    assert_eq!(d.film.filter, Filter::Gaussian { stddev: 0.5 });
    let d = load_in(&dir, &sensor("<rfilter type=\"tent\"/>"), &[]).unwrap();
    assert_eq!(d.film.filter, Filter::Tent { radius: 1.0 });
    let d = load_in(
        &dir,
        &sensor("<rfilter type=\"gaussian\"><float name=\"stddev\" value=\"0.8\"/></rfilter>"),
        &[],
    )
    .unwrap();
    assert_eq!(d.film.filter, Filter::Gaussian { stddev: 0.8 });
    // A sensor without a film gets Mitsuba's default hdrfilm (768×576, gaussian).
    let d = load_in(
        &dir,
        "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n</scene>\n",
        &[],
    )
    .unwrap();
    assert_eq!((d.film.width, d.film.height), (768, 576));
    assert_eq!(d.film.filter, Filter::MITSUBA_DEFAULT);
    let e = load_in(&dir, &sensor("<rfilter type=\"mitchell\"/>"), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("scene.xml:4:") && e.contains("negative lobes"),
        "{e}"
    );
    let e = load_in(
        &dir,
        &sensor("<rfilter type=\"tent\"><float name=\"radius\" value=\"-1\"/></rfilter>"),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("scene.xml:4:") && e.contains("radius = -1"),
        "{e}"
    );
    let e = load_in(
        &dir,
        &sensor("<rfilter type=\"box\"/><string name=\"pixel_format\" value=\"xyz\"/>"),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("pixel_format \"xyz\""), "{e}");
    // Mitsuba's film defaults: 768×576.
    let d = load_in(&dir, &sensor("<rfilter type=\"box\"/>"), &[]).unwrap();
    assert_eq!((d.film.width, d.film.height), (768, 576));
    assert_eq!((d.spp, d.sampler.as_str()), (4, "independent"));
    assert_eq!(d.integrator, ptlab::scene::IntegratorDesc::default());
    let e = load_in(&dir, "<scene version=\"3.0.0\">\n</scene>\n", &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("scene.xml:1:") && e.contains("no <sensor>"),
        "{e}"
    );
    fails(
        &dir,
        r#"    <integrator type="path"><integer name="max_depth" value="-2"/></integrator>"#,
        "max_depth",
        &["max_depth"],
    );
}

#[test]
fn version_one_scenes_are_upgraded() {
    let dir = tmpdir("v1");
    let xml = r#"<scene version="0.6.0">
    <integrator type="path"><integer name="maxDepth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="toWorld"><lookAt origin="0,0,0" target="0,0,1" up="0,1,0"/></transform>
        <film type="hdrfilm"><rfilter type="box"/></film>
    </sensor>
    <shape type="rectangle"><bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.2"/></bsdf></shape>
</scene>"#;
    let d = load_in(&dir, xml, &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.integrator.max_depth, 3);
    assert!(
        matches!(&d.bsdfs[0], Bsdf::Diffuse { reflectance: Texture::Constant(c) } if *c == Vec3::splat(0.2))
    );
    // Mitsuba 3's upgrade_from_v1 turns uoffset/voffset/uscale/vscale into to_uv =
    // scale · translate: uv (0, 0) ↦ (uscale·uoffset, vscale·voffset).
    let xml = xml.replace(
        r#"<rgb name="diffuseReflectance" value="0.2"/>"#,
        r#"<texture type="checkerboard" name="diffuseReflectance">
            <float name="uoffset" value="0.25"/><float name="uscale" value="4"/>
            <float name="vscale" value="2"/></texture>"#,
    );
    let d = load_in(&dir, &xml, &[]).unwrap_or_else(|e| panic!("{e}"));
    let Bsdf::Diffuse {
        reflectance: Texture::Checkerboard { to_uv, .. },
    } = &d.bsdfs[0]
    else {
        panic!("{:?}", d.bsdfs[0]);
    };
    let uv = |u: f32, v: f32| *to_uv * Vec3::new(u, v, 1.0);
    assert!(
        (uv(0.0, 0.0) - Vec3::new(1.0, 0.0, 1.0))
            .abs()
            .max_element()
            < 1e-6,
        "{}",
        uv(0.0, 0.0)
    );
    assert!(
        (uv(0.5, 0.5) - Vec3::new(3.0, 1.0, 1.0))
            .abs()
            .max_element()
            < 1e-6
    );
    // 2.x documents are read exactly like 3.x ones.
    let v2 = scene_xml("").replace("3.0.0", "2.1.0");
    load_in(&dir, &v2, &[]).unwrap();
}

#[test]
fn content_hash_covers_meshes() {
    let dir = tmpdir("hash");
    write(&dir, "q.obj", QUAD_OBJ);
    let body = r#"    <shape type="obj"><string name="filename" value="q.obj"/></shape>"#;
    let a = ok(&dir, body).content_hash;
    assert_eq!(a, ok(&dir, body).content_hash);
    write(&dir, "q.obj", QUAD_OBJ.replace("v 1 1 0", "v 1 1 0.5"));
    assert_ne!(a, ok(&dir, body).content_hash);
}

#[test]
fn load_str_resolves_against_base_dir() {
    let dir = tmpdir("str");
    write(&dir, "q.obj", QUAD_OBJ);
    let xml = scene_xml(r#"    <shape type="obj"><string name="filename" value="q.obj"/></shape>"#);
    let d = scene::load_str(&xml, &dir, &[]).unwrap();
    assert_eq!(d.triangle_count(), 2);
    assert!(d.source.is_none());
    let e = scene::load_str("<scene version=\"3.0.0\"><shape", &dir, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("<string>:1:") && e.contains("malformed XML"),
        "{e}"
    );
}

/// The shared real scenes, when `PTLAB_EXTERNAL_SCENES` names their folder (skips otherwise).
#[test]
fn external_scenes() {
    let Some(root) = std::env::var_os("PTLAB_EXTERNAL_SCENES") else {
        eprintln!("PTLAB_EXTERNAL_SCENES not set: skipping the external scenes");
        return;
    };
    let root = PathBuf::from(root);

    // Cornell box: 8 OBJ meshes, quads split → 38 triangles, one area light.
    let cbox = scene::load(&root.join("cbox/cbox-rgb.xml"), &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(cbox.meshes.len(), 8);
    assert_eq!(cbox.triangle_count(), 38);
    assert_eq!(cbox.emitters.len(), 1);
    assert!(
        matches!(&cbox.emitters[0], Emitter::Area { radiance, .. } if approx(*radiance, Vec3::new(18.387, 10.9873, 2.75357)))
    );
    assert_eq!(
        (cbox.film.width, cbox.film.height, cbox.spp),
        (256, 256, 256)
    );
    assert_eq!(cbox.integrator.max_depth, 6);
    assert!(
        (cbox.camera.fov_x_deg - 39.3077).abs() < 1e-3,
        "square film: smaller = x"
    );
    assert_eq!(
        (cbox.camera.near_clip, cbox.camera.far_clip),
        (10.0, 2800.0)
    );
    assert!(approx(
        cbox.camera.to_world.transform_point3(Vec3::ZERO),
        Vec3::new(278.0, 273.0, -800.0)
    ));
    let light = cbox.meshes.iter().find(|m| m.emitter.is_some()).unwrap();
    assert!(light.name.contains("cbox_luminaire.obj"));
    assert!(
        matches!(&cbox.bsdfs[light.bsdf as usize], Bsdf::Diffuse { reflectance: Texture::Constant(c) } if approx(*c, Vec3::new(0.936461, 0.740433, 0.705267)))
    );
    let over = scene::load(
        &root.join("cbox/cbox-rgb.xml"),
        &[("spp".into(), "16".into()), ("res".into(), "64".into())],
    )
    .unwrap();
    assert_eq!((over.spp, over.film.width), (16, 64));

    // The spectral variants load with their spectra converted as Mitsuba's RGB variants
    // convert them (Mitsuba 3.9.1 scalar_rgb, mi.traverse: white box reflectance
    // [0.735013, 0.735625, 0.736264], light radiance [20.7108, 10.8546, 2.77115]).
    for f in ["cbox/cbox-spectral.xml", "cbox/cbox.xml"] {
        let d = scene::load(&root.join(f), &[]).unwrap_or_else(|e| panic!("{f}: {e}"));
        let light = d.meshes.iter().find(|m| m.emitter.is_some()).unwrap();
        let Emitter::Area { radiance, .. } = &d.emitters[light.emitter.unwrap() as usize] else {
            panic!("{f}: area light expected");
        };
        assert!(
            ((*radiance - Vec3::new(20.7108, 10.8546, 2.77115)) / *radiance)
                .abs()
                .max_element()
                < 2e-5,
            "{f}: {radiance}"
        );
        assert!(d.bsdfs.iter().any(
            |b| matches!(b, Bsdf::Diffuse { reflectance: Texture::Constant(c) }
            if (*c - Vec3::new(0.735013, 0.735625, 0.736264)).abs().max_element() < 1e-5)
        ));
    }

    // Bunny: the whole scene, envmap included.
    let bunny_xml = root.join("bunny_envmap/scene.xml");
    let d = scene::load(&bunny_xml, &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.triangle_count(), 69451 + 2);
    assert_eq!(d.emitters.len(), 1);
    assert!(matches!(d.emitters[0], Emitter::Envmap(_)));
    // The same scene without its envmap, through `load_str`.
    let text = std::fs::read_to_string(&bunny_xml).unwrap();
    let start = text.find("<emitter type=\"envmap\">").unwrap();
    let end = start + text[start..].find("</emitter>").unwrap() + "</emitter>".len();
    let stripped = format!("{}{}", &text[..start], &text[end..]);
    let d = scene::load_str(&stripped, &root.join("bunny_envmap"), &[])
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(d.meshes.len(), 2);
    assert_eq!(d.meshes[0].indices.len(), 69451);
    assert_eq!(d.triangle_count(), 69451 + 2);
    assert!(d.meshes[0].normals.is_empty(), "face_normals=true");
    assert_eq!((d.film.width, d.spp, d.integrator.max_depth), (256, 256, 8));
    assert!((d.camera.fov_x_deg - 30.0).abs() < 1e-4);
    assert!(
        matches!(&d.bsdfs[d.meshes[0].bsdf as usize], Bsdf::RoughConductor { distribution: MicrofacetKind::Ggx, alpha_u, .. } if alpha_u.eval_1(Vec2::ZERO) == 0.2)
    );
    // The floor: 4× scaled rectangle rotated to face +Y.
    let floor = &d.meshes[1];
    let [a, b, c] = floor.indices[0].map(|i| floor.positions[i as usize]);
    assert!(approx((b - a).cross(c - a).normalize(), Vec3::Y));
    assert!((a.length() - 32f32.sqrt()).abs() < 1e-4);
}

#[test]
fn path_and_alias_tags() {
    let dir = tmpdir("pathalias");
    write(&dir, "assets/q.obj", QUAD_OBJ);
    let d = ok(
        &dir,
        r#"    <path value="assets"/>
    <bsdf type="diffuse" id="a"><rgb name="reflectance" value="0.3"/></bsdf>
    <alias id="a" as="b"/>
    <shape type="obj"><string name="filename" value="q.obj"/><ref id="b"/></shape>"#,
    );
    assert_eq!(d.meshes.len(), 1);
    assert!(
        matches!(&d.bsdfs[d.meshes[0].bsdf as usize], Bsdf::Diffuse { reflectance: Texture::Constant(c) } if approx(*c, Vec3::splat(0.3)))
    );
    fails(
        &dir,
        r#"    <alias id="zz" as="b"/>"#,
        "alias",
        &["\"zz\" not found"],
    );
    fails(
        &dir,
        r#"    <bsdf type="diffuse" id="a"/>
    <bsdf type="diffuse" id="a"/> <!-- second -->"#,
        "second",
        &["duplicate id \"a\""],
    );
}

/// `<path>` resolves as Mitsuba 3's parser does (checked against Mitsuba 3.9.1 on this
/// layout, which is the documentation scenes'): each file has its own resolver — its folder
/// in front of its includer's resolver — so an included file's relative `<path>` is found
/// through the including scene's folder, and the included file's `<path>` folders do not
/// outlive it; shapes are instantiated under the root file's resolver.
#[test]
fn path_resolves_per_file_like_mitsuba() {
    let root = tmpdir("pathmitsuba");
    write(&root, "common/meshes/m.obj", QUAD_OBJ);
    write(&root, "common/flat.spd", "400 0.5\n700 0.5\n");
    write(
        &root,
        "docs/scenes/include/only/dim.spd",
        "400 0.2\n700 0.2\n",
    );
    write(
        &root,
        "docs/scenes/include/inc.xml",
        r#"<scene version="3.0.0">
  <path value="../../common"/>
  <path value="only"/>
  <shape type="obj"><string name="filename" value="meshes/m.obj"/>
    <bsdf type="diffuse"><spectrum name="reflectance" filename="dim.spd"/></bsdf></shape>
</scene>"#,
    );
    let main = |spd: &str| {
        format!(
            r#"<scene version="3.0.0">
  <path value="../../common"/>
  <sensor type="perspective"/>
  <include filename="include/inc.xml"/>
  <shape type="obj"><string name="filename" value="meshes/m.obj"/>
    <bsdf type="diffuse"><spectrum name="reflectance" filename="{spd}"/></bsdf></shape>
</scene>"#
        )
    };
    let scene = write(&root, "docs/scenes/main.xml", main("flat.spd"));
    let d = ptlab::scene::mitsuba::load(&scene, &[]).unwrap();
    assert_eq!(d.meshes.len(), 2);
    // Mitsuba 3.9.1: [0.497671, 0.499878, 0.497455] and [0.199068, 0.199951, 0.198982].
    let want = [
        Vec3::new(0.199068, 0.199951, 0.198982),
        Vec3::new(0.497671, 0.499878, 0.497455),
    ];
    for (m, w) in d.meshes.iter().zip(want) {
        let Bsdf::Diffuse {
            reflectance: Texture::Constant(c),
        } = &d.bsdfs[m.bsdf as usize]
        else {
            panic!("diffuse expected");
        };
        assert!((*c - w).abs().max_element() < 1e-5, "{c} vs {w}");
    }
    // The include's `<path value="only"/>` is gone once the include ends.
    let scene = write(&root, "docs/scenes/main2.xml", main("dim.spd"));
    let e = ptlab::scene::mitsuba::load(&scene, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("main2.xml:6") && e.contains("\"dim.spd\" not found"),
        "{e}"
    );
    // A `<path>` found nowhere names the places tried.
    let scene = write(
        &root,
        "docs/scenes/main3.xml",
        r#"<scene version="3.0.0"><sensor type="perspective"/><path value="nowhere"/></scene>"#,
    );
    let e = ptlab::scene::mitsuba::load(&scene, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("folder \"nowhere\" not found (looked for"),
        "{e}"
    );
}

/// An unsupported plugin inside a top-level object that nothing references (an exporter's
/// unused material) is a warning naming the object and the plugin with their file:line;
/// the same object referenced by a shape is still an error; a top-level `<sampler id>`
/// referenced by the sensor is the scene's sampler with its parameters.
#[test]
fn unreferenced_unsupported_objects_warn_and_top_level_samplers_resolve() {
    let dir = tmpdir("unreferenced");
    write(&dir, "q.obj", QUAD_OBJ);
    let unused = r#"    <bsdf type="diffuse" id="unused">
        <texture type="wood" name="reflectance"/> <!-- wood -->
    </bsdf>
    <bsdf type="principled" id="also_unused"/> <!-- principled -->"#;
    let d = ok(
        &dir,
        &format!(
            "{unused}\n    <shape type=\"obj\"><string name=\"filename\" value=\"q.obj\"/></shape>"
        ),
    );
    assert_eq!(
        (d.meshes.len(), d.warnings.len()),
        (1, 2),
        "{:?}",
        d.warnings
    );
    let xml = scene_xml(unused);
    let w = &d.warnings[0];
    assert!(
        w.contains(&format!("scene.xml:{}:", line_of(&xml, "id=\"unused\"")))
            && w.contains("bsdf \"diffuse\" (id \"unused\")")
            && w.contains(&format!(
                "scene.xml:{}: unsupported texture plugin \"wood\"",
                line_of(&xml, "wood")
            )),
        "{w}"
    );
    assert!(
        d.warnings[1].contains("unsupported bsdf plugin \"principled\""),
        "{}",
        d.warnings[1]
    );
    // Referenced, the same material is an error.
    fails(
        &dir,
        &format!(
            "{unused}\n    <shape type=\"obj\"><string name=\"filename\" value=\"q.obj\"/><ref id=\"unused\"/></shape>"
        ),
        "wood",
        &["unsupported texture plugin \"wood\""],
    );
    // A bad parameter in an unreferenced object stays an error (only missing plugins warn).
    fails(
        &dir,
        r#"    <bsdf type="diffuse" id="u"><float name="reflectanse" value="0.5"/></bsdf>"#,
        "reflectanse",
        &["reflectanse"],
    );
    // Top-level sampler through <ref>, Mitsuba's documentation-scene layout.
    let xml = r#"<scene version="3.0.0">
    <sampler type="orthogonal" id="s">
        <integer name="sample_count" value="49"/>
        <integer name="seed" value="3"/>
        <boolean name="jitter" value="false"/>
    </sampler>
    <sensor type="perspective"><ref id="s"/></sensor>
</scene>"#;
    let d = load_in(&dir, xml, &[]).unwrap();
    assert_eq!((d.sampler.as_str(), d.spp), ("orthogonal", 49));
    assert_eq!(
        d.sampler_params,
        scene::SceneSamplerParams {
            seed: 3,
            jitter: Some(false),
            strength: Some(2)
        }
    );
}

/// Every prefix of valid inputs is either loaded or rejected, never a panic.
#[test]
fn truncated_inputs_never_panic() {
    let dir = tmpdir("prefix");
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
        property float y\nproperty float z\nproperty float u\nproperty float v\nelement face 1\n\
        property list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for v in [0f32, 0., 0., 0., 0., 1., 0., 0., 1., 0., 0., 1., 0., 0., 1.] {
        ply.extend(v.to_le_bytes());
    }
    ply.push(3);
    for i in [0i32, 1, 2] {
        ply.extend(i.to_le_bytes());
    }
    for n in 0..ply.len() {
        let _ = ptlab::scene::ply::parse(&ply[..n], Path::new("p.ply"));
    }
    assert!(ptlab::scene::ply::parse(&ply, Path::new("p.ply")).is_ok());
    let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 -2/1/1 3/-1/-1\n";
    for n in 0..obj.len() {
        let _ = ptlab::scene::obj::parse(&obj[..n], Path::new("o.obj"), true);
    }
    let xml = scene_xml(
        r#"    <default name="r" value="0.5"/>
    <shape type="sphere"><float name="radius" value="$r"/>
        <transform name="to_world"><rotate x="1" angle="30"/><translate value="1 2 3"/></transform>
        <bsdf type="twosided"><bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf></bsdf>
    </shape>"#,
    );
    let mut loaded = 0;
    for n in (0..xml.len()).filter(|&n| xml.is_char_boundary(n)) {
        if scene::load_str(&xml[..n], &dir, &[]).is_ok() {
            loaded += 1;
        }
    }
    assert!(scene::load_str(&xml, &dir, &[]).is_ok());
    assert!(loaded <= 2, "only (nearly) complete documents load");
}

/// `plastic`, `roughplastic`, `mask` and named conductors: Mitsuba's defaults when omitted
/// (plastic: int_ior "polypropylene" 1.49 over "air", diffuse 0.5, linear; roughplastic:
/// Beckmann, α 0.1, visible-normal sampling; mask: opacity 0.5), explicit values when given,
/// and a file:line error for each kind of bad parameter.
#[test]
fn plastics_mask_and_named_conductors() {
    let dir = tmpdir("materials");
    let sphere = |bsdf: &str| {
        format!("<shape type=\"sphere\"><float name=\"radius\" value=\"1\"/>{bsdf}</shape>")
    };
    let body = [
        sphere(r#"<bsdf type="plastic"/>"#),
        sphere(
            r#"<bsdf type="plastic"><float name="int_ior" value="1.7"/><string name="ext_ior" value="water"/>
               <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.4"/><boolean name="nonlinear" value="true"/></bsdf>"#,
        ),
        sphere(r#"<bsdf type="roughplastic"/>"#),
        sphere(
            r#"<bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/>
               <boolean name="sample_visible" value="false"/></bsdf>"#,
        ),
        sphere(r#"<bsdf type="mask"><bsdf type="diffuse"/></bsdf>"#),
        sphere(r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#),
        sphere(
            r#"<bsdf type="roughconductor"><string name="material" value="Cu"/></bsdf>"#,
        ),
        sphere(r#"<bsdf type="conductor"><string name="material" value="none"/></bsdf>"#),
    ]
    .join("\n");
    let d = ok(&dir, &body);
    let b = |i: usize| &d.bsdfs[d.spheres[i].bsdf as usize];
    match b(0) {
        Bsdf::Plastic(p) => {
            assert_eq!(p.eta, 1.49f32 / 1.000_277);
            assert!(!p.nonlinear);
            assert!(matches!(p.diffuse_reflectance, Texture::Constant(c) if c == Vec3::splat(0.5)));
        }
        other => panic!("{other:?}"),
    }
    match b(1) {
        Bsdf::Plastic(p) => {
            assert_eq!(p.eta, 1.7f32 / 1.333);
            assert!(p.nonlinear);
            assert!(
                matches!(p.diffuse_reflectance, Texture::Constant(c) if c == Vec3::new(0.2, 0.3, 0.4))
            );
        }
        other => panic!("{other:?}"),
    }
    match b(2) {
        Bsdf::RoughPlastic(p) => {
            assert_eq!(
                (p.distribution, p.alpha, p.sample_visible),
                (MicrofacetKind::Beckmann, 0.1, true)
            );
            assert_eq!(p.eta, 1.49f32 / 1.000_277);
            // The precomputed coating: nearly all light enters at normal incidence
            // (1 − F(0) ≈ 0.96), much less at grazing; internal reflectance near the
            // smooth interface's Fdr(1/1.49) = 0.59.
            assert!(
                (p.transmittance(1.0) - 0.961).abs() < 0.01,
                "{}",
                p.transmittance(1.0)
            );
            assert!(
                p.transmittance(0.0) < 0.5 * p.transmittance(1.0),
                "grazing transmittance {}",
                p.transmittance(0.0)
            );
            assert!(
                (p.internal_reflectance() - 0.59).abs() < 0.05,
                "{}",
                p.internal_reflectance()
            );
        }
        other => panic!("{other:?}"),
    }
    match b(3) {
        Bsdf::RoughPlastic(p) => {
            assert_eq!(
                (p.distribution, p.alpha, p.sample_visible),
                (MicrofacetKind::Ggx, 0.3, false)
            )
        }
        other => panic!("{other:?}"),
    }
    match b(4) {
        Bsdf::Mask { opacity, nested } => {
            assert!(matches!(opacity, Texture::Constant(c) if *c == Vec3::splat(0.5)));
            assert!(matches!(**nested, Bsdf::Diffuse { .. }));
        }
        other => panic!("{other:?}"),
    }
    // Mitsuba 3.9.1's RGB values (src/bsdf/named_conductors.rs).
    match b(5) {
        Bsdf::Conductor { eta, k, .. } => {
            assert_eq!(*eta, Vec3::new(0.143_035_98, 0.375_307_08, 1.442_045_3));
            assert_eq!(*k, Vec3::new(3.982_997, 2.385_556_5, 1.603_359_2));
        }
        other => panic!("{other:?}"),
    }
    match b(6) {
        Bsdf::RoughConductor {
            eta,
            k,
            distribution,
            alpha_u,
            ..
        } => {
            assert_eq!(*eta, Vec3::new(0.201_005_47, 0.923_749_5, 1.102_215_4));
            assert_eq!(*k, Vec3::new(3.913_262_1, 2.453_045_1, 2.142_089_8));
            assert_eq!(
                (*distribution, alpha_u.eval_1(Vec2::ZERO)),
                (MicrofacetKind::Beckmann, 0.1)
            );
        }
        other => panic!("{other:?}"),
    }
    match b(7) {
        Bsdf::Conductor { eta, k, .. } => assert_eq!((*eta, *k), (Vec3::ZERO, Vec3::ONE)),
        other => panic!("{other:?}"),
    }

    fails(
        &dir,
        &sphere(r#"<bsdf type="plastic"><float name="int_ior" value="-1"/></bsdf>"#),
        "plastic",
        // Refused by the domain check where the parameter is read (issue 19).
        &["parameter int_ior = -1, outside its domain: expected a finite number > 0"],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="plastic"><string name="int_ior" value="unobtainium"/></bsdf>"#),
        "unobtainium",
        &["unable to find an IOR value for \"unobtainium\""],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="plastic"><float name="diffuse_reflectanse" value="0.3"/></bsdf>"#),
        "diffuse_reflectanse",
        &["diffuse_reflectance"],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="roughplastic"><float name="int_ior" value="1.000277"/></bsdf>"#),
        "roughplastic",
        &["must be positive and differ"],
    );
    fails(
        &dir,
        &sphere(
            r#"<bsdf type="roughplastic"><float name="alpha_u" value="0.1"/><float name="alpha_v" value="0.3"/></bsdf>"#,
        ),
        "roughplastic",
        &["anisotropic"],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="roughplastic"><string name="distribution" value="phong"/></bsdf>"#),
        "phong",
        &["invalid distribution \"phong\""],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="mask"><float name="opacity" value="0.3"/></bsdf>"#),
        "mask",
        &["child BSDF not specified"],
    );
    fails(
        &dir,
        &sphere("<bsdf type=\"mask\"><bsdf type=\"diffuse\"/>\n<bsdf type=\"conductor\"/></bsdf>"),
        "conductor",
        &["more than one child BSDF"],
    );
    fails(
        &dir,
        &sphere(r#"<bsdf type="conductor"><string name="material" value="Gold"/></bsdf>"#),
        "Gold",
        &["unknown conductor material \"Gold\"", "Au", "none"],
    );
    fails(
        &dir,
        &sphere(
            r#"<bsdf type="conductor"><string name="material" value="Au"/><rgb name="k" value="1"/></bsdf>"#,
        ),
        "conductor",
        &["either (eta, k) or material"],
    );
    // A mask (null lobe = transmission) cannot be nested in twosided, as in Mitsuba.
    fails(
        &dir,
        &sphere(
            "<bsdf type=\"twosided\">\n<bsdf type=\"mask\"><bsdf type=\"diffuse\"/></bsdf></bsdf>",
        ),
        "mask",
        &["transmission"],
    );
}
/// A serialized mesh file written byte by byte from Mitsuba's format description
/// (`src/shapes/serialized.cpp`), independently of ptlab's writer: version 3 (no name,
/// `u32` end-of-file offsets), `raw` the uncompressed payload of each mesh.
fn serialized_v3(raws: &[Vec<u8>]) -> Vec<u8> {
    use std::io::Write;
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for raw in raws {
        offsets.push(out.len() as u32);
        out.extend_from_slice(&0x041Cu16.to_le_bytes());
        out.extend_from_slice(&3u16.to_le_bytes());
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        z.write_all(raw).unwrap();
        out.extend_from_slice(&z.finish().unwrap());
    }
    for o in &offsets {
        out.extend_from_slice(&o.to_le_bytes());
    }
    out.extend_from_slice(&(raws.len() as u32).to_le_bytes());
    out
}

/// One triangle `(0,0,0) (1,0,0) (0,1,0)` (+ optional normals +Z and uvs), single precision.
fn raw_triangle(normals: bool, uvs: bool, colors: bool, shift: f32) -> Vec<u8> {
    let mut flags = 0x1000u32;
    if normals {
        flags |= 0x0001;
    }
    if uvs {
        flags |= 0x0002;
    }
    if colors {
        flags |= 0x0008;
    }
    let mut r = flags.to_le_bytes().to_vec();
    r.extend_from_slice(&3u64.to_le_bytes());
    r.extend_from_slice(&1u64.to_le_bytes());
    let f =
        |r: &mut Vec<u8>, v: &[f32]| v.iter().for_each(|x| r.extend_from_slice(&x.to_le_bytes()));
    f(
        &mut r,
        &[shift, 0.0, 0.0, shift + 1.0, 0.0, 0.0, shift, 1.0, 0.0],
    );
    if normals {
        f(&mut r, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    }
    if uvs {
        f(&mut r, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
    }
    if colors {
        f(&mut r, &[1.0; 9]);
    }
    for i in [0u32, 1, 2] {
        r.extend_from_slice(&i.to_le_bytes());
    }
    r
}

/// `serialized` (`src/shapes/serialized.cpp`): version-3 files written by hand load with
/// their positions, normals (transformed), uvs, skipped vertex colours and `shape_index`;
/// version-4 double-precision files from ptlab's writer round-trip with names; bad input
/// (wrong magic, out-of-range `shape_index`, truncation, bad index) is an error naming the
/// scene line and the file.
#[test]
fn serialized_meshes() {
    let dir = tmpdir("serialized");
    write(
        &dir,
        "m.serialized",
        serialized_v3(&[
            raw_triangle(true, true, true, 0.0),
            raw_triangle(false, false, false, 5.0),
        ]),
    );
    let d = ok(
        &dir,
        r#"    <shape type="serialized">
        <string name="filename" value="m.serialized"/>
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
    </shape>"#,
    );
    let m = &d.meshes[0];
    assert_eq!(m.indices, vec![[0, 1, 2]]);
    assert!((m.positions[2] - Vec3::new(0.0, 0.0, 1.0)).length() < 1e-6);
    // The file's +Z normals rotate with the shape (about +X by 90°: +Z → −Y).
    assert!(
        (m.normals[0] - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-6,
        "{:?}",
        m.normals
    );
    assert_eq!(m.uvs[1], Vec2::new(1.0, 0.0));
    let d = ok(
        &dir,
        r#"    <shape type="serialized">
        <string name="filename" value="m.serialized"/>
        <integer name="shape_index" value="1"/>
    </shape>"#,
    );
    let m = &d.meshes[0];
    assert_eq!(m.positions[0], Vec3::new(5.0, 0.0, 0.0));
    // No normals in the file: Mitsuba recomputes smooth vertex normals.
    assert_eq!(m.normals, vec![Vec3::Z; 3]);
    assert!(m.uvs.is_empty());
    let d = ok(
        &dir,
        r#"    <shape type="serialized">
        <string name="filename" value="m.serialized"/>
        <boolean name="face_normals" value="true"/>
    </shape>"#,
    );
    assert!(d.meshes[0].normals.is_empty());

    // Version 4, double precision, names, via ptlab's writer.
    let pos = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
    let idx = [[0u32, 1, 2], [0, 2, 3]];
    let mesh = |name, double| ptlab::scene::serialized::WriteMesh {
        name,
        positions: &pos,
        normals: &[],
        uvs: &[],
        colors: &[],
        indices: &idx,
        face_normals: false,
        double,
    };
    let bytes = ptlab::scene::serialized::write(&[mesh("a", false), mesh("b", true)], 4);
    write(&dir, "v4.serialized", &bytes);
    let d = ok(
        &dir,
        r#"    <shape type="serialized">
        <string name="filename" value="v4.serialized"/>
        <integer name="shape_index" value="1"/>
    </shape>"#,
    );
    assert_eq!(d.meshes[0].positions, pos.to_vec());
    assert_eq!(d.meshes[0].indices, idx.to_vec());
    assert!(
        d.meshes[0].name.contains("v4.serialized@1"),
        "{}",
        d.meshes[0].name
    );

    let shape = |file: &str, index: i32| {
        format!(
            "    <shape type=\"serialized\">\n        <string name=\"filename\" value=\"{file}\"/>\n        <integer name=\"shape_index\" value=\"{index}\"/>\n    </shape>"
        )
    };
    fails(
        &dir,
        &shape("m.serialized", 2),
        "shape type",
        &["m.serialized", "shape_index 2 is out of range", "2 meshes"],
    );
    fails(
        &dir,
        &shape("m.serialized", -1),
        "shape type",
        &["shape_index = -1"],
    );
    write(&dir, "bad.serialized", b"\x1c\x05\x03\x00garbage");
    fails(
        &dir,
        &shape("bad.serialized", 0),
        "shape type",
        &["bad.serialized", "invalid file format identifier 0x051C"],
    );
    let mut cut = serialized_v3(&[raw_triangle(true, false, false, 0.0)]);
    cut.truncate(cut.len() - 16);
    write(&dir, "cut.serialized", &cut);
    fails(
        &dir,
        &shape("cut.serialized", 0),
        "shape type",
        &["cut.serialized", "mesh 0"],
    );
    let mut raw = raw_triangle(false, false, false, 0.0);
    let n = raw.len();
    raw[n - 4..].copy_from_slice(&7u32.to_le_bytes());
    write(&dir, "index.serialized", serialized_v3(&[raw]));
    fails(
        &dir,
        &shape("index.serialized", 0),
        "shape type",
        &["vertex index 7, but there are 3 vertices"],
    );
}

/// `shapegroup` + `instance` (`src/shapes/{shapegroup,instance}.cpp`): a group renders only
/// through instances, each placing the members with `instance.to_world · shape.to_world`;
/// nested groups, emitters inside a group and instances without a group are errors.
#[test]
fn shapegroups_and_instances() {
    let dir = tmpdir("instance");
    let d = ok(
        &dir,
        r#"    <shape type="shapegroup" id="g">
        <shape type="rectangle">
            <transform name="to_world"><translate x="1"/></transform>
        </shape>
    </shape>
    <shape type="instance">
        <ref id="g"/>
        <transform name="to_world"><scale value="2"/></transform>
    </shape>
    <shape type="instance">
        <ref id="g"/>
        <transform name="to_world"><translate y="10"/></transform>
    </shape>"#,
    );
    assert_eq!(d.meshes.len(), 2, "the group itself is not rendered");
    let lo = |m: &ptlab::scene::Mesh| {
        m.positions
            .iter()
            .fold(Vec3::splat(f32::INFINITY), |a, &p| a.min(p))
    };
    // Rectangle [−1,1]² → translate x 1 → [0,2]×[−1,1] → scale 2 → [0,4]×[−2,2].
    assert_eq!(lo(&d.meshes[0]), Vec3::new(0.0, -2.0, 0.0));
    assert_eq!(lo(&d.meshes[1]), Vec3::new(0.0, 9.0, 0.0));
    assert!(d.meshes[0].name.starts_with(ptlab::scene::INSTANCE_PREFIX));
    fails(
        &dir,
        r#"    <shape type="shapegroup" id="g">
        <shape type="rectangle"><emitter type="area"/></shape>
    </shape>"#,
        "<shape type=\"rectangle\"",
        &["instancing of emitters is not supported"],
    );
    fails(
        &dir,
        r#"    <shape type="shapegroup" id="g">
        <shape type="shapegroup"/>
    </shape>"#,
        "<shape type=\"shapegroup\"/>",
        &["nested instancing is not permitted"],
    );
    fails(
        &dir,
        r#"    <shape type="instance"/>"#,
        "instance",
        &["an instance needs a shapegroup"],
    );
}

/// `spot` and `directional` (`src/emitters/{spot,directional}.cpp`) with Mitsuba's
/// defaults (cutoff 20°, beam width ¾ of it; irradiance 1), `direction` or `to_world`.
#[test]
fn spot_and_directional_emitters() {
    let dir = tmpdir("spot");
    let d = ok(
        &dir,
        r#"    <emitter type="spot">
        <transform name="to_world"><lookat origin="0,2,0" target="0,0,0" up="0,0,1"/></transform>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="0,0,-2"/>
        <rgb name="irradiance" value="3"/>
    </emitter>
    <emitter type="directional">
        <transform name="to_world"><rotate x="1" angle="90"/></transform>
    </emitter>"#,
    );
    let Emitter::Spot(s) = &d.emitters[0] else {
        panic!("{:?}", d.emitters[0])
    };
    assert_eq!(s.position, Vec3::new(0.0, 2.0, 0.0));
    assert!((s.cutoff_angle - 20f32.to_radians()).abs() < 1e-6);
    assert!((s.cos_beam_width - 15f32.to_radians().cos()).abs() < 1e-6);
    assert_eq!(s.intensity, Vec3::ONE);
    let Emitter::Directional(a) = &d.emitters[1] else {
        panic!()
    };
    assert_eq!(
        (a.direction, a.irradiance),
        (Vec3::new(0.0, 0.0, -1.0), Vec3::splat(3.0))
    );
    let Emitter::Directional(b) = &d.emitters[2] else {
        panic!()
    };
    assert!(
        (b.direction - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-6,
        "{:?}",
        b.direction
    );
    assert_eq!(b.irradiance, Vec3::ONE);
    // A beam width past the cutoff is Mitsuba's hard-edged cone (falloff 1 up to the cutoff).
    let d = ok(
        &dir,
        r#"    <emitter type="spot"><float name="cutoff_angle" value="10"/><float name="beam_width" value="12"/></emitter>"#,
    );
    let Emitter::Spot(s) = &d.emitters[0] else {
        panic!()
    };
    let inside = Vec3::new(9.9f32.to_radians().sin(), 0.0, 9.9f32.to_radians().cos());
    assert_eq!(
        (s.falloff(inside), s.falloff(Vec3::new(0.2, 0.0, 1.0))),
        (1.0, 0.0)
    );
    fails(
        &dir,
        r#"    <emitter type="spot"><float name="beam_width" value="-1"/></emitter>"#,
        "spot",
        &["beam_width = -1"],
    );
    fails(
        &dir,
        r#"    <emitter type="directional"><vector name="direction" value="0,0,0"/></emitter>"#,
        "directional",
        &["non-zero"],
    );
}

/// `thinlens` (`src/sensors/thinlens.cpp`): `aperture_radius` is required, `focus_distance`
/// defaults to `far_clip`; `perspective` has no lens.
#[test]
fn thinlens_sensor() {
    let dir = tmpdir("thinlens");
    let xml = |params: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"thinlens\">\n{params}\n<film type=\"hdrfilm\"><rfilter type=\"box\"/></film>\n</sensor>\n</scene>\n"
        )
    };
    let d = load_in(
        &dir,
        &xml("<float name=\"aperture_radius\" value=\"0.1\"/><float name=\"focus_distance\" value=\"3\"/>"),
        &[],
    )
    .unwrap();
    let l = d.camera.lens.unwrap();
    assert_eq!((l.aperture_radius, l.focus_distance), (0.1, 3.0));
    let d = load_in(
        &dir,
        &xml("<float name=\"aperture_radius\" value=\"0.1\"/><float name=\"far_clip\" value=\"50\"/>"),
        &[],
    )
    .unwrap();
    assert_eq!(d.camera.lens.unwrap().focus_distance, 50.0);
    let e = load_in(&dir, &xml(""), &[]).unwrap_err().to_string();
    assert!(
        e.contains("scene.xml:2:") && e.contains("aperture_radius"),
        "{e}"
    );
    assert!(ok(&dir, "").camera.lens.is_none());
}

/// Issue 19: loading is linear in the number of elements. For every layout of
/// `scene::stress` (spheres pretty-printed, on one line, with one `<default>` each), ten
/// times the elements take well under 40 times as long (linear: 10×; the quadratic loader
/// this replaced took about 100× per decade). Best of five loads each, so that a busy
/// machine's noise (and the other tests running beside this one) does not decide.
/// Ignored by default, as every timing in this project (docs/benchmarks.md): run it with
/// `cargo test --release --test loader -- --ignored load_time` on a quiet machine;
/// `benches/loader.rs` and the `loader-scale` experiment measure the same sweep.
#[test]
#[ignore = "a timing ratio: run with --ignored on a quiet machine"]
fn load_time_is_linear_in_the_element_count() {
    use ptlab::scene::stress::{Layout, spheres_xml};
    let best = |xml: &str| {
        (0..5)
            .map(|_| {
                let t = std::time::Instant::now();
                let d = scene::load_str(xml, Path::new("."), &[]).unwrap();
                assert!(!d.spheres.is_empty());
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    for layout in Layout::ALL {
        let small = best(&spheres_xml(2_000, layout));
        let large = best(&spheres_xml(20_000, layout));
        assert!(
            large < 40.0 * small,
            "{layout:?}: 2 000 spheres {small:.4} s, 20 000 spheres {large:.4} s"
        );
    }
}

/// Property: the analytic sphere's texture coordinates and `dp/du` follow its `to_world`
/// rotation and mirroring as Mitsuba's `sphere.cpp` does (object-space uv). The expected
/// values are Mitsuba 3.9.1 `scalar_rgb`'s `ray_intersect` on a unit sphere with these
/// transforms, rays from `−3·d` along `d` (printed by a short Python script).
/// One case: the `to_world` transform's XML, the ray direction, Mitsuba's uv and dp/du.
type SphereUvCase = (&'static str, [f32; 3], [f32; 2], [f32; 3]);

#[test]
fn sphere_uv_follows_to_world_like_mitsuba() {
    let dir = tmpdir("sphere-uv");
    let cases: [SphereUvCase; 6] = [
        (
            r#"<rotate z="1" angle="225"/>"#,
            [1.0, 0.3, 0.2],
            [0.921387, 0.560247],
            [1.77322, -5.91072, 0.0],
        ),
        (
            r#"<rotate z="1" angle="225"/>"#,
            [0.2, 1.0, -0.5],
            [0.0935836, 0.354899],
            [5.53204, -1.10641, 0.0],
        ),
        (
            r#"<scale x="-1"/>"#,
            [1.0, 0.3, 0.2],
            [0.953613, 0.560247],
            [-1.77322, 5.91072, 0.0],
        ),
        (
            r#"<scale x="-1"/>"#,
            [0.2, 1.0, -0.5],
            [0.781416, 0.354899],
            [-5.53204, 1.10641, 0.0],
        ),
        (
            r#"<scale y="-1"/><rotate z="1" angle="30"/>"#,
            [1.0, 0.3, 0.2],
            [0.536947, 0.560247],
            [-1.77322, 5.91072, 0.0],
        ),
        (
            r#"<scale y="-1"/><rotate z="1" angle="30"/>"#,
            [0.2, 1.0, -0.5],
            [0.36475, 0.354899],
            [-5.53204, 1.10641, 0.0],
        ),
    ];
    for (tf, d, uv, dp_du) in cases {
        let desc = ok(
            &dir,
            &format!(r#"<shape type="sphere"><transform name="to_world">{tf}</transform></shape>"#),
        );
        let scene = ptlab::scene::Scene::build(desc).unwrap();
        let d = Vec3::from(d).normalize();
        let hit = scene
            .intersect(&ptlab::math::Ray::new(-3.0 * d, d, f32::INFINITY))
            .unwrap_or_else(|| panic!("{tf}: ray {d} misses"));
        assert!(
            (hit.uv - Vec2::from(uv)).abs().max_element() < 1e-4,
            "{tf}, d = {d}: uv {} (Mitsuba {uv:?})",
            hit.uv
        );
        assert!(
            (hit.dp_du - Vec3::from(dp_du)).abs().max_element() < 1e-3,
            "{tf}, d = {d}: dp/du {} (Mitsuba {dp_du:?})",
            hit.dp_du
        );
    }
}

/// Property: the unbounded wavelength:value spectra of the documentation's `blendbsdf` gold
/// conductor become the RGB values Mitsuba 3.9.1 `scalar_rgb` gives them (read back with
/// `mi.traverse`: eta (0.0452341, 0.585709, 1.33692), k (3.38869, 2.34904, 1.87516)).
#[test]
fn conductor_spectra_in_rgb_like_mitsuba() {
    let dir = tmpdir("conductor-spectra");
    let desc = ok(
        &dir,
        r#"<bsdf type="conductor" id="gold">
            <spectrum name="eta" value="300:1.8, 400:1.65, 500:0.9, 600:0.2, 700:0.16, 800:0.18"/>
            <spectrum name="k" value="300:1.92, 400:1.95, 500:1.95, 600:2.97, 700:3.8, 800:5.12"/>
        </bsdf>
        <shape type="sphere"><ref id="gold"/></shape>"#,
    );
    let Bsdf::Conductor { eta, k, .. } = &desc.bsdfs[desc.spheres[0].bsdf as usize] else {
        panic!("{:?}", desc.bsdfs)
    };
    let close = |a: Vec3, b: [f32; 3]| (a - Vec3::from(b)).abs().max_element() < 1e-4;
    assert!(close(*eta, [0.0452341, 0.585709, 1.33692]), "eta {eta}");
    assert!(close(*k, [3.38869, 2.34904, 1.87516]), "k {k}");
}
