//! Mitsuba's `cylinder` shape (`src/shapes/cylinder.cpp`): loader parameters (`p0`, `p1`,
//! `radius`, `to_world` with uniform scale, `flip_normals`), ray hits against an
//! independent vector-form solution in world space, the surface interaction (uv, dp/du,
//! normal), open ends, and area-emitter sampling (χ² against its solid-angle pdf).

mod common;

use common::chi2::{Chi2Test, Domain};
use common::{close, rng, u2};
use ptlab::emitter::{AreaShape, Emitter};
use ptlab::math::{Mat4, PI, Ray, Rgb, Vec3};
use ptlab::scene::{self, Scene};
use rand::RngExt;
use std::path::Path;

/// A world-space tube: start, unit axis, radius, length.
#[derive(Clone, Copy)]
struct Tube {
    p0: Vec3,
    axis: Vec3,
    r: f32,
    len: f32,
}

impl Tube {
    /// Every intersection of the line `o + t d` with the open tube, in f64 and in vector
    /// form (component of `o − p0` and `d` orthogonal to the axis) — independent of the
    /// object-space transform the renderer uses. Returns the sorted `t`s with the axial
    /// coordinate of each point inside `[0, len]`.
    fn hits(&self, o: Vec3, d: Vec3) -> Vec<f64> {
        let (a, p0) = (self.axis.as_dvec3(), self.p0.as_dvec3());
        let (w, d) = (o.as_dvec3() - p0, d.as_dvec3());
        let (wp, dp) = (w - a * w.dot(a), d - a * d.dot(a));
        let (qa, qb, qc) = (
            dp.dot(dp),
            2.0 * wp.dot(dp),
            wp.dot(wp) - (self.r as f64).powi(2),
        );
        let disc = qb * qb - 4.0 * qa * qc;
        if qa == 0.0 || disc < 0.0 {
            return Vec::new();
        }
        let mut ts: Vec<f64> = [
            (-qb - disc.sqrt()) / (2.0 * qa),
            (-qb + disc.sqrt()) / (2.0 * qa),
        ]
        .into_iter()
        .filter(|&t| {
            let z = (w + d * t).dot(a);
            t > 0.0 && (0.0..=self.len as f64).contains(&z)
        })
        .collect();
        ts.sort_by(f64::total_cmp);
        ts
    }
}

fn load(shape: &str) -> Scene {
    let xml = format!(
        r#"<scene version="3.0.0">
            <sensor type="perspective">
                <transform name="to_world"><lookat origin="0, 0, 9" target="0, 0, 0" up="0, 1, 0"/></transform>
                <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
            </sensor>
            {shape}
        </scene>"#
    );
    Scene::build(scene::load_str(&xml, Path::new("."), &[]).unwrap()).unwrap()
}

/// Random rays at cylinders given by `p0`/`p1`/`radius` under a rotating, translating,
/// uniformly scaling `to_world`: each hit distance is the first root of the independent
/// world-space solution, the hit point lies on the tube, the normal is radial (outward,
/// or inward with `flip_normals`), uv is `(φ / 2π, z / length)` with `v` matching the axial
/// coordinate, `dp/dv = length · axis` and `|dp/du| = 2π r`. Misses agree too.
#[test]
fn hits_match_independent_solution() {
    let mut r = rng(31);
    let mut hits = 0;
    for (flip, p0, p1, radius, scale) in [
        (false, Vec3::ZERO, Vec3::Z, 1.0, 1.0),
        (
            true,
            Vec3::new(0.3, -0.2, 0.1),
            Vec3::new(-0.5, 0.8, 0.6),
            0.4,
            1.5,
        ),
        (
            false,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, -2.0),
            0.7,
            0.5,
        ),
    ] {
        let shape = format!(
            r#"<shape type="cylinder">
                <point name="p0" x="{}" y="{}" z="{}"/><point name="p1" x="{}" y="{}" z="{}"/>
                <float name="radius" value="{radius}"/><boolean name="flip_normals" value="{flip}"/>
                <transform name="to_world">
                    <scale value="{scale}"/><rotate x="1" y="2" z="0.5" angle="37"/><translate x="0.2" y="-0.4" z="0.3"/>
                </transform>
            </shape>"#,
            p0.x, p0.y, p0.z, p1.x, p1.y, p1.z
        );
        let scene = load(&shape);
        let tw = Mat4::from_translation(Vec3::new(0.2, -0.4, 0.3))
            * Mat4::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 37f32.to_radians())
            * Mat4::from_scale(Vec3::splat(scale));
        let (w0, w1) = (tw.transform_point3(p0), tw.transform_point3(p1));
        let tube = Tube {
            p0: w0,
            axis: (w1 - w0).normalize(),
            r: radius * scale,
            len: (w1 - w0).length(),
        };
        for _ in 0..4000 {
            let o = Vec3::new(r.random(), r.random(), r.random()) * 8.0 - Vec3::splat(4.0);
            let target = w0
                + (w1 - w0) * r.random::<f32>()
                + Vec3::new(r.random(), r.random(), r.random()) * (2.0 * tube.r)
                - Vec3::splat(tube.r);
            let d = (target - o).normalize();
            let want = tube.hits(o, d);
            let got = scene.intersect(&Ray::new(o, d, f32::INFINITY));
            match (want.first(), got) {
                (None, None) => {}
                (Some(&t), Some(h)) => {
                    hits += 1;
                    assert!(close(h.t, t as f32, 1e-4, 1e-5), "t {} vs {t}", h.t);
                    let rel = h.p - tube.p0;
                    let z = rel.dot(tube.axis);
                    let radial = rel - tube.axis * z;
                    assert!(close(radial.length(), tube.r, 1e-4, 1e-6), "off the tube");
                    let n_out = radial.normalize();
                    let n_want = if flip { -n_out } else { n_out };
                    assert!((h.ng - n_want).length() < 1e-3, "{} vs {n_want}", h.ng);
                    assert!((h.frame.n - n_want).length() < 1e-3);
                    assert!(
                        close(h.uv.y, z / tube.len, 1e-4, 1e-5),
                        "v {} vs {}",
                        h.uv.y,
                        z / tube.len
                    );
                    assert!((0.0..=1.0).contains(&h.uv.x));
                    assert!((h.dp_dv - tube.axis * tube.len).length() < 1e-3 * tube.len);
                    assert!(close(h.dp_du.length(), 2.0 * PI * tube.r, 1e-3, 0.0));
                    assert!(h.dp_du.dot(tube.axis).abs() < 1e-3 && h.dp_du.dot(n_out).abs() < 1e-3);
                }
                (w, g) => {
                    // Grazing rays may disagree within round-off; anything else is a bug.
                    let graze = w.map_or(0.0, |&t| {
                        let p = o.as_dvec3() + d.as_dvec3() * t;
                        let rel = p - tube.p0.as_dvec3();
                        let z = rel.dot(tube.axis.as_dvec3());
                        (z.min(tube.len as f64 - z)).abs()
                    });
                    assert!(graze < 1e-4, "{w:?} vs {:?} (o {o}, d {d})", g.map(|h| h.t));
                }
            }
        }
    }
    assert!(hits > 3000, "only {hits} hits: the test rays miss");
}

/// Open ends: a ray along the axis through the tube hits nothing; a ray from inside hits
/// the inner wall, whose normal (outward) faces away from the ray's origin.
#[test]
fn open_ends_and_inside() {
    let scene = load(r#"<shape type="cylinder"><float name="radius" value="0.5"/></shape>"#);
    assert!(
        scene
            .intersect(&Ray::new(Vec3::new(0.1, 0.0, -3.0), Vec3::Z, f32::INFINITY))
            .is_none()
    );
    let h = scene
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 0.5), Vec3::X, f32::INFINITY))
        .expect("the inner wall");
    assert!(close(h.t, 0.5, 1e-5, 0.0) && (h.ng - Vec3::X).length() < 1e-5);
    // φ = 0 at +X, v = z / length.
    assert!(h.uv.x.abs() < 1e-5 || (h.uv.x - 1.0).abs() < 1e-5);
    assert!(close(h.uv.y, 0.5, 1e-5, 0.0));
    let h = scene
        .intersect(&Ray::new(Vec3::new(0.0, 0.0, 0.25), Vec3::Y, f32::INFINITY))
        .unwrap();
    assert!(close(h.uv.x, 0.25, 1e-5, 0.0) && close(h.uv.y, 0.25, 1e-5, 0.0));
}

/// Non-uniform scaling across the axis is refused with the plugin's location.
#[test]
fn non_uniform_scale_is_an_error() {
    let xml = r#"<scene version="3.0.0"><shape type="cylinder">
        <transform name="to_world"><scale x="1" y="2" z="1"/></transform></shape></scene>"#;
    let e = scene::load_str(xml, Path::new("."), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("non-uniform scaling") && e.contains(":1"), "{e}");
}

/// Area emitter on a cylinder: directions sampled from an outside point have the pdf
/// `pdf_surface` gives at the front-facing hit, `dist² / (|cos θ| · 2π r l)`, and weight
/// `radiance / pdf`; about the fraction of the tube facing the point is valid. The χ²
/// test of the directions against that density is run from a point inside a tube with
/// `flip_normals` (inward normals), where the whole visible wall faces the point: seen from
/// outside, the density has a 1/cos singularity at the silhouette that the test's
/// quadrature of expected bin counts cannot integrate.
#[test]
fn area_cylinder_sampling_chi2() {
    let to_world = Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0))
        * Mat4::from_rotation_x(0.4)
        * Mat4::from_rotation_z(0.3);
    let (radius, length) = (0.6f32, 1.5f32);
    let emitter = |flip_normals| Emitter::Area {
        radiance: Rgb::splat(3.0),
        shape: AreaShape::Cylinder {
            to_world,
            radius,
            length,
            flip_normals,
        },
    };
    let tube = Tube {
        p0: to_world.transform_point3(Vec3::ZERO),
        axis: to_world.transform_vector3(Vec3::Z),
        r: radius,
        len: length,
    };
    // The first hit of a direction from `o` and the emitter's normal there, if it faces `o`.
    let front = |o: Vec3, d: Vec3, flip: bool| -> Option<(f32, Vec3)> {
        let t = *tube.hits(o, d).first()? as f32;
        let rel = o + d * t - tube.p0;
        let n = (rel - tube.axis * rel.dot(tube.axis)).normalize();
        let n = if flip { -n } else { n };
        (n.dot(d) < 0.0).then_some((t, n))
    };
    let area = 2.0 * PI * radius * length;
    let mut r = rng(17);

    let (e, o) = (emitter(false), Vec3::new(0.3, -0.5, 0.2));
    let mut valid = 0;
    for _ in 0..20_000 {
        let Some(s) = e.sample_direction(o, u2(&mut r)) else {
            continue;
        };
        valid += 1;
        let Some((dist, n)) = front(o, s.d, false) else {
            // Only round-off at a silhouette or an end circle may lose the hit.
            let rel = o + s.d * s.dist - tube.p0;
            let z = rel.dot(tube.axis);
            let n = (rel - tube.axis * z).normalize();
            assert!(
                n.dot(s.d).abs() < 1e-3 || z.min(length - z) < 1e-4,
                "a valid sample that faces the point has no hit: cos {}, z {z}",
                n.dot(s.d)
            );
            continue;
        };
        assert!(close(dist, s.dist, 1e-3, 1e-5));
        // f32 round-off of the re-found hit grows as 1/cos at grazing points: compare
        // pointwise away from the silhouette.
        if n.dot(s.d).abs() < 1e-2 {
            continue;
        }
        let pdf = e.pdf_surface(o, o + s.d * dist, n, s.d, dist);
        let tol = 1e-4 / n.dot(s.d).abs();
        assert!(close(s.pdf, pdf, tol, 0.0), "{} vs {pdf}", s.pdf);
        assert!(close(
            pdf,
            dist * dist / (n.dot(s.d).abs() * area),
            1e-4,
            0.0
        ));
        assert!(close(s.weight.x, 3.0 / s.pdf, 1e-4, 0.0));
    }
    // A bit under half the tube faces a point at about 3.7 radii from the axis.
    assert!(valid > 7_000 && valid < 10_000, "{valid}");

    let (e, o) = (emitter(true), tube.p0 + tube.axis * 0.5 + Vec3::X * 0.2);
    let t = Chi2Test::new(
        "area cylinder (inside, inward normals)",
        Domain::sphere(),
        6,
    );
    t.run(
        |u| e.sample_direction(o, u).map(|s| s.d),
        |d| {
            front(o, d, true).map_or(0.0, |(dist, n)| {
                e.pdf_surface(o, o + d * dist, n, d, dist) as f64
            })
        },
        &mut r,
    )
    .unwrap();
}
