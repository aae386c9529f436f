//! Wavefront OBJ reader for Mitsuba's `obj` shape (`src/shapes/obj.cpp`).
//!
//! Reads `v`, `vt`, `vn` and `f` with every index form (`v`, `v/vt`, `v//vn`, `v/vt/vn`),
//! 1-based or negative (relative to the data read so far; Mitsuba itself rejects negative
//! indices). Polygons are fan-triangulated `(v0, vi−1, vi)` exactly as Mitsuba does, and
//! each distinct `(v, vt, vn)` triple becomes one vertex, numbered in order of first use as
//! in Mitsuba. With `flip_tex_coords` (Mitsuba's default) `v` becomes `1 − v`. Grouping,
//! smoothing and material statements (`g o s usemtl mtllib`) and the non-surface
//! statements `vp l p` are ignored, as Mitsuba ignores them; free-form geometry (`curv`,
//! `surf`, …) is an error rather than silently missing.

use super::Mesh;
use super::shapes::Geometry;
use crate::error::Error;
use crate::math::{Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use std::collections::HashMap;
use std::path::Path;

/// Reads an OBJ file's bytes into an object-space mesh.
pub fn parse(bytes: &[u8], path: &Path, flip_tex_coords: bool) -> crate::Result<Mesh> {
    let text = String::from_utf8_lossy(bytes);
    let mut v: Vec<Vec3> = Vec::new();
    let mut vt: Vec<Vec2> = Vec::new();
    let mut vn: Vec<Vec3> = Vec::new();
    // (v, vt, vn) with 0 for "absent" → output vertex; corners kept with their line.
    let mut map: HashMap<(u32, u32, u32), u32> = HashMap::new();
    let mut keys: Vec<((u32, u32, u32), usize)> = Vec::new();
    let mut indices: Vec<[u32; 3]> = Vec::new();

    for (ln, line) in text.lines().enumerate() {
        let line_no = ln + 1;
        let err = |msg: String| Error::parse(path, line_no, msg);
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_whitespace();
        let Some(kw) = words.next() else { continue };
        let mut floats = |n: usize, what: &str| -> crate::Result<Vec<f32>> {
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                let w = words
                    .next()
                    .ok_or_else(|| err(format!("\"{what}\" needs {n} numbers")))?;
                let x: f32 = w
                    .parse()
                    .map_err(|_| err(format!("malformed number \"{w}\" in \"{what}\"")))?;
                out.push(x);
            }
            Ok(out)
        };
        match kw {
            "v" => {
                let p = floats(3, "v")?;
                v.push(Vec3::new(p[0], p[1], p[2]));
            }
            "vn" => {
                let n = floats(3, "vn")?;
                vn.push(Vec3::new(n[0], n[1], n[2]));
            }
            "vt" => {
                let t = floats(2, "vt")?;
                let y = if flip_tex_coords { 1.0 - t[1] } else { t[1] };
                vt.push(Vec2::new(t[0], y));
            }
            "f" => {
                let mut corners: Vec<u32> = Vec::new();
                for w in words {
                    let key = corner(w, v.len(), vt.len(), vn.len()).map_err(&err)?;
                    if key.0 as usize > v.len() {
                        return Err(err(format!(
                            "face references vertex {} but only {} are defined so far",
                            key.0,
                            v.len()
                        )));
                    }
                    let next = map.len() as u32;
                    let id = *map.entry(key).or_insert_with(|| {
                        keys.push((key, line_no));
                        next
                    });
                    corners.push(id);
                }
                if corners.len() < 3 {
                    return Err(err(format!(
                        "face with {} vertices; at least 3 are needed",
                        corners.len()
                    )));
                }
                for i in 2..corners.len() {
                    indices.push([corners[0], corners[i - 1], corners[i]]);
                }
            }
            "g" | "o" | "s" | "usemtl" | "mtllib" | "vp" | "l" | "p" => {}
            other => {
                return Err(err(format!("unsupported OBJ statement \"{other}\"")));
            }
        }
    }

    let mut mesh = Mesh {
        name: path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        indices,
        ..Mesh::default()
    };
    let any_vt = keys.iter().any(|((_, t, _), _)| *t != 0);
    let any_vn = keys.iter().any(|((_, _, n), _)| *n != 0);
    mesh.positions.reserve_exact(keys.len());
    for &((pi, ti, ni), line_no) in &keys {
        let err = |msg: String| Error::parse(path, line_no, msg);
        mesh.positions.push(v[pi as usize - 1]);
        if any_vt {
            if ti == 0 {
                return Err(err(
                    "face corner without a texture coordinate in a mesh whose other corners \
                     have them (Mitsuba would leave it undefined)"
                        .into(),
                ));
            }
            let t = vt.get(ti as usize - 1).ok_or_else(|| {
                err(format!(
                    "reference to texture coordinate {ti}, but the file has {}",
                    vt.len()
                ))
            })?;
            mesh.uvs.push(*t);
        }
        if any_vn {
            if ni == 0 {
                return Err(err(
                    "face corner without a normal in a mesh whose other corners have them \
                     (Mitsuba would leave it undefined)"
                        .into(),
                ));
            }
            let n = vn.get(ni as usize - 1).ok_or_else(|| {
                err(format!(
                    "reference to normal {ni}, but the file has {}",
                    vn.len()
                ))
            })?;
            mesh.normals.push(*n);
        }
    }
    Ok(mesh)
}

/// Parses one face corner `v[/vt[/vn]]` into 1-based absolute indices (0 = absent).
fn corner(w: &str, nv: usize, nt: usize, nn: usize) -> Result<(u32, u32, u32), String> {
    let mut parts = w.split('/');
    let mut idx = |count: usize, what: &str, required: bool| -> Result<u32, String> {
        match parts.next() {
            None | Some("") if !required => Ok(0),
            None | Some("") => Err(format!("face corner \"{w}\" lacks a {what} index")),
            Some(s) => {
                let i: i64 = s.parse().map_err(|_| {
                    format!("malformed {what} index \"{s}\" in face corner \"{w}\"")
                })?;
                let abs = if i < 0 { count as i64 + 1 + i } else { i };
                if abs <= 0 || abs > u32::MAX as i64 {
                    return Err(format!("invalid {what} index {i} in face corner \"{w}\""));
                }
                Ok(abs as u32)
            }
        }
    };
    let v = idx(nv, "vertex", true)?;
    let t = idx(nt, "texture coordinate", false)?;
    let n = idx(nn, "normal", false)?;
    if parts.next().is_some() {
        return Err(format!("face corner \"{w}\" has more than three indices"));
    }
    Ok((v, t, n))
}

// ---------------------------------------------------------------- parameters

/// `obj.cpp`'s parameters (besides `filename`, read by the graph walk with the file):
/// `face_normals` false, `flip_tex_coords` true.
pub(crate) fn from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::File {
        obj: true,
        face_normals: p.bool_or("face_normals", false)?,
        flip_tex: p.bool_or("flip_tex_coords", true)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.obj")
    }

    #[test]
    fn quads_negative_indices_and_flipped_uvs() {
        let text = "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
                    vt 0 0\nvt 1 0.25\nvn 0 0 1\ng grp\ns off\nusemtl m\n\
                    f -4/1/1 -3/2/1 -2/2/1 -1/1/1\n";
        let m = parse(text.as_bytes(), p(), true).unwrap();
        assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.uvs[1], Vec2::new(1.0, 0.75));
        assert_eq!(m.normals.len(), 4);
        let unflipped = parse(text.as_bytes(), p(), false).unwrap();
        assert_eq!(unflipped.uvs[1], Vec2::new(1.0, 0.25));
    }

    #[test]
    fn all_index_forms_and_vertex_sharing() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\n\
                    f 1//1 2//1 3//1\nf 2//1 4//1 3//1\n";
        let m = parse(text.as_bytes(), p(), true).unwrap();
        assert_eq!(m.positions.len(), 4, "shared corners are one vertex");
        assert_eq!(m.indices[1], [1, 3, 2]);
        let plain = parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", p(), true).unwrap();
        assert!(plain.normals.is_empty() && plain.uvs.is_empty());
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse(b"v 0 0 0\nv 1 0 0\nf 1 2 3\n", p(), true)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.obj:3:") && e.contains("vertex 3"), "{e}");
        let e = parse(b"v 0 zero 0\n", p(), true).unwrap_err().to_string();
        assert!(e.starts_with("t.obj:1:") && e.contains("\"zero\""), "{e}");
        let e = parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/5 3/5\n", p(), true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("texture coordinate 5"), "{e}");
        let e = parse(b"curv 0 1 2\n", p(), true).unwrap_err().to_string();
        assert!(e.contains("curv"), "{e}");
    }
}
