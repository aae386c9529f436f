//! Stanford PLY reader for Mitsuba's `ply` shape (`src/shapes/ply.cpp`).
//!
//! ASCII and binary (little/big endian) files; properties in any order and of any scalar
//! type; `vertex` needs `x y z`, may carry `nx ny nz` (all three) and texture coordinates
//! under the names Mitsuba accepts, in its order of preference: `u v`, `texture_u
//! texture_v`, `s t`. `face` needs a list `vertex_indices` (or `vertex_index`); triangles are
//! taken as they are and larger polygons are fan-triangulated `(v0, vi, vi+1)` (Mitsuba
//! itself reads triangles only). UVs are not flipped (Mitsuba flips OBJ uvs only).
//!
//! Other `vertex` and `face` properties become mesh attributes as Mitsuba's
//! `find_other_fields` (`src/shapes/ply.h`) groups them: `r g b [a]` (or `red green blue
//! [alpha]`) → `{vertex|face}_color`; contiguous `{prefix}_{c}` fields whose one-letter
//! postfixes follow one of the sequences `x y z`, `r g b`, `0 1 2`, `1 2 3` → one attribute
//! of 1–3 channels named `{vertex|face}_{prefix}` (`…_{prefix}_color` for `r g b`).
//! Integer-typed values are normalised to [0, 1] and sRGB-decoded, as Mitsuba's struct
//! conversion (`Normalized | Gamma`) does. Fields that fit no group (no `_` postfix, a
//! repeated prefix, a broken sequence, four channels) are skipped, where Mitsuba warns.
//! Other elements are skipped, as Mitsuba skips them.
//!
//! The reader checks every count in the header against the bytes left in the file before
//! allocating anything, so a corrupt header is an error, not an out-of-memory abort.

use super::shapes::Geometry;
use super::{Mesh, MeshAttribute};
use crate::error::Error;
use crate::math::{Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "long" | "int64" => Ty::I64,
            "ulong" | "uint64" => Ty::U64,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::I64 | Ty::U64 | Ty::F64 => 8,
        }
    }
    fn is_int(self) -> bool {
        !matches!(self, Ty::F32 | Ty::F64)
    }
    /// The largest value of an integer type (what Mitsuba's `Normalized` divides by).
    fn int_max(self) -> f64 {
        match self {
            Ty::I8 => i8::MAX as f64,
            Ty::U8 => u8::MAX as f64,
            Ty::I16 => i16::MAX as f64,
            Ty::U16 => u16::MAX as f64,
            Ty::I32 => i32::MAX as f64,
            Ty::U32 => u32::MAX as f64,
            Ty::I64 => i64::MAX as f64,
            Ty::U64 => u64::MAX as f64,
            Ty::F32 | Ty::F64 => 1.0,
        }
    }
}

#[derive(Clone, Debug)]
enum Kind {
    Scalar(Ty),
    List { count: Ty, item: Ty },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
    /// Header line, for messages.
    line: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Le,
    Be,
}

/// Where the values come from: a binary cursor or an ASCII token stream.
enum Source<'a> {
    Binary {
        data: &'a [u8],
        pos: usize,
        big: bool,
    },
    Ascii {
        text: &'a [u8],
        pos: usize,
        line: usize,
    },
}

struct Reader<'a, 'p> {
    src: Source<'a>,
    path: &'p Path,
}

impl Reader<'_, '_> {
    fn err(&self, what: impl Into<String>) -> Error {
        match &self.src {
            Source::Binary { .. } => Error::format(self.path, what),
            Source::Ascii { line, .. } => Error::parse(self.path, *line, what),
        }
    }

    /// Next ASCII token (`None` at the end of the data).
    fn token(&mut self) -> Option<&str> {
        let Source::Ascii { text, pos, line } = &mut self.src else {
            return None;
        };
        while *pos < text.len() && text[*pos].is_ascii_whitespace() {
            if text[*pos] == b'\n' {
                *line += 1;
            }
            *pos += 1;
        }
        let start = *pos;
        while *pos < text.len() && !text[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        if start == *pos {
            return None;
        }
        std::str::from_utf8(&text[start..*pos]).ok()
    }

    /// Reads one value of type `ty` as f64 (exact for every integer a mesh can index).
    fn value(&mut self, ty: Ty, what: &str) -> crate::Result<f64> {
        match &mut self.src {
            Source::Binary { data, pos, big } => {
                let n = ty.size();
                if *pos + n > data.len() {
                    let (p, l) = (*pos, data.len());
                    return Err(self.err(format!(
                        "truncated binary data: {what} needs {n} bytes at offset {p}, but the file ends at {l}"
                    )));
                }
                let b = &data[*pos..*pos + n];
                *pos += n;
                let big = *big;
                macro_rules! rd {
                    ($t:ty) => {{
                        let a: [u8; std::mem::size_of::<$t>()] = b.try_into().unwrap();
                        (if big {
                            <$t>::from_be_bytes(a)
                        } else {
                            <$t>::from_le_bytes(a)
                        }) as f64
                    }};
                }
                Ok(match ty {
                    Ty::I8 => rd!(i8),
                    Ty::U8 => rd!(u8),
                    Ty::I16 => rd!(i16),
                    Ty::U16 => rd!(u16),
                    Ty::I32 => rd!(i32),
                    Ty::U32 => rd!(u32),
                    Ty::I64 => rd!(i64),
                    Ty::U64 => rd!(u64),
                    Ty::F32 => rd!(f32),
                    Ty::F64 => rd!(f64),
                })
            }
            Source::Ascii { .. } => {
                let Some(tok) = self.token().map(str::to_owned) else {
                    return Err(self.err(format!("unexpected end of file while reading {what}")));
                };
                let v: f64 = tok
                    .parse()
                    .map_err(|_| self.err(format!("malformed number \"{tok}\" for {what}")))?;
                if ty.is_int() && v.fract() != 0.0 {
                    return Err(self.err(format!("{what}: expected an integer, found \"{tok}\"")));
                }
                Ok(v)
            }
        }
    }

    fn bytes_left(&self) -> usize {
        match &self.src {
            Source::Binary { data, pos, .. } => data.len() - pos,
            Source::Ascii { text, pos, .. } => text.len() - pos,
        }
    }
}

/// Parses the header; returns the format, the elements and the offset of the body.
fn header(bytes: &[u8], path: &Path) -> crate::Result<(Format, Vec<Element>, usize)> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(Error::format(
                path,
                "PLY header is not terminated by \"end_header\"",
            ));
        };
        let line = String::from_utf8_lossy(&bytes[pos..pos + len]).into_owned();
        pos += len + 1;
        line_no += 1;
        let err = |msg: String| Error::parse(path, line_no, msg);
        let words: Vec<&str> = line.split_whitespace().collect();
        if line_no == 1 {
            if words != ["ply"] {
                return Err(err("not a PLY file (the first line must be \"ply\")".into()));
            }
            continue;
        }
        match words.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                format = Some(match words.get(1).copied() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::Le,
                    Some("binary_big_endian") => Format::Be,
                    other => {
                        return Err(err(format!("unknown PLY format {:?}", other.unwrap_or(""))));
                    }
                });
            }
            Some("element") => {
                let (Some(name), Some(count), None) = (words.get(1), words.get(2), words.get(3))
                else {
                    return Err(err(format!("malformed element line \"{line}\"")));
                };
                let count: u64 = count
                    .parse()
                    .map_err(|_| err(format!("malformed element count \"{count}\"")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(err("property before any element".into()));
                };
                let bad_ty = |t: &str| err(format!("unknown PLY property type \"{t}\""));
                let prop = match words.as_slice() {
                    ["property", "list", c, i, name] => Property {
                        name: name.to_string(),
                        kind: Kind::List {
                            count: Ty::parse(c).ok_or_else(|| bad_ty(c))?,
                            item: Ty::parse(i).ok_or_else(|| bad_ty(i))?,
                        },
                    },
                    ["property", t, name] => Property {
                        name: name.to_string(),
                        kind: Kind::Scalar(Ty::parse(t).ok_or_else(|| bad_ty(t))?),
                    },
                    _ => return Err(err(format!("malformed property line \"{line}\""))),
                };
                if let Kind::List { count, .. } = prop.kind
                    && !count.is_int()
                {
                    return Err(err("list count type must be an integer type".into()));
                }
                el.props.push(prop);
            }
            Some("end_header") => break,
            Some(w) => return Err(err(format!("unexpected header keyword \"{w}\""))),
        }
    }
    let format = format.ok_or_else(|| Error::format(path, "PLY header has no \"format\" line"))?;
    Ok((format, elements, pos))
}

/// Reads a PLY file's bytes into an object-space mesh.
pub fn parse(bytes: &[u8], path: &Path) -> crate::Result<Mesh> {
    let (format, elements, body) = header(bytes, path)?;
    let body_bytes = &bytes[body..];
    let mut r = Reader {
        src: match format {
            Format::Ascii => Source::Ascii {
                text: body_bytes,
                pos: 0,
                line: bytes[..body].iter().filter(|&&b| b == b'\n').count() + 1,
            },
            Format::Le | Format::Be => Source::Binary {
                data: body_bytes,
                pos: 0,
                big: format == Format::Be,
            },
        },
        path,
    };

    // Refuse counts the file cannot possibly hold, before allocating for them.
    let mut min_total: u128 = 0;
    for el in &elements {
        let per: u128 = match format {
            // Every value takes at least one character and one separator.
            Format::Ascii => 2 * el.props.len().max(1) as u128,
            _ => el
                .props
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(t) => t.size(),
                    Kind::List { count, .. } => count.size(),
                })
                .sum::<usize>()
                .max(1) as u128,
        };
        min_total += per * el.count as u128;
        if min_total > body_bytes.len() as u128 + 1 {
            return Err(Error::parse(
                path,
                el.line,
                format!(
                    "header claims {} \"{}\" elements, which need at least {min_total} bytes, \
                     but only {} bytes follow the header",
                    el.count,
                    el.name,
                    body_bytes.len()
                ),
            ));
        }
    }

    let mut mesh = Mesh {
        name: path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        ..Mesh::default()
    };
    let mut seen_vertex = false;
    let mut seen_face = false;
    for el in &elements {
        match el.name.as_str() {
            "vertex" => {
                if seen_vertex {
                    return Err(Error::parse(
                        path,
                        el.line,
                        "more than one \"vertex\" element",
                    ));
                }
                seen_vertex = true;
                read_vertices(&mut r, el, &mut mesh)?;
            }
            "face" => {
                if seen_face {
                    return Err(Error::parse(
                        path,
                        el.line,
                        "more than one \"face\" element",
                    ));
                }
                seen_face = true;
                read_faces(&mut r, el, &mut mesh)?;
            }
            _ => {
                for i in 0..el.count {
                    for p in &el.props {
                        skip(&mut r, p, &el.name, i)?;
                    }
                }
            }
        }
    }
    if !seen_vertex {
        return Err(Error::format(path, "PLY file has no \"vertex\" element"));
    }
    if r.bytes_left() > 0 {
        let trailing = match &mut r.src {
            Source::Ascii { .. } => r.token().is_some(),
            Source::Binary { .. } => true,
        };
        if trailing {
            return Err(r.err(format!(
                "trailing content after the last element ({} bytes)",
                r.bytes_left()
            )));
        }
    }
    let n = mesh.positions.len() as u64;
    for (f, t) in mesh.indices.iter().enumerate() {
        if let Some(&bad) = t.iter().find(|&&i| i as u64 >= n) {
            return Err(Error::format(
                path,
                format!("face {f} references vertex {bad}, but there are only {n} vertices"),
            ));
        }
    }
    Ok(mesh)
}

fn skip(r: &mut Reader, p: &Property, el: &str, i: u64) -> crate::Result<()> {
    match p.kind {
        Kind::Scalar(t) => {
            r.value(t, &format!("{el} {i} property \"{}\"", p.name))?;
        }
        Kind::List { count, item } => {
            let what = format!("{el} {i} list \"{}\"", p.name);
            let n = list_len(r, count, &what)?;
            for _ in 0..n {
                r.value(item, &what)?;
            }
        }
    }
    Ok(())
}

fn list_len(r: &mut Reader, count: Ty, what: &str) -> crate::Result<usize> {
    let n = r.value(count, what)?;
    if n < 0.0 {
        return Err(r.err(format!("{what}: negative list length {n}")));
    }
    Ok(n as usize)
}

/// Mitsuba's `find_other_fields` (`src/shapes/ply.h`): the attributes (name, property
/// indices) among `props`, for element kind `kind` (`"vertex_"` or `"face_"`), ignoring
/// `reserved` names and list properties.
fn attribute_groups(
    props: &[Property],
    kind: &str,
    reserved: &[&str],
) -> Vec<(String, Vec<usize>)> {
    let scalar = |name: &str| {
        props
            .iter()
            .position(|p| p.name == name && matches!(p.kind, Kind::Scalar(_)))
    };
    let mut groups = Vec::new();
    let mut used: Vec<usize> = Vec::new();
    for names in [["r", "g", "b", "a"], ["red", "green", "blue", "alpha"]] {
        if let (Some(r), Some(g), Some(b)) = (scalar(names[0]), scalar(names[1]), scalar(names[2]))
        {
            let mut fields = vec![r, g, b];
            fields.extend(scalar(names[3]));
            used.extend(&fields);
            groups.push((format!("{kind}color"), fields));
            break;
        }
    }
    const POSTFIXES: [&[u8; 4]; 4] = [b"xr01", b"yg12", b"zb23", b"wa34"];
    let mut encountered: Vec<String> = Vec::new();
    // The attribute being read: prefix, postfix category, field indices.
    let mut current: Option<(String, usize, Vec<usize>)> = None;
    let flush = |current: &mut Option<(String, usize, Vec<usize>)>,
                 groups: &mut Vec<(String, Vec<usize>)>,
                 encountered: &mut Vec<String>| {
        if let Some((prefix, cat, fields)) = current.take()
            && (1..=3).contains(&fields.len())
        {
            let color = if cat == 1 { "_color" } else { "" };
            groups.push((format!("{kind}{prefix}{color}"), fields));
            encountered.push(prefix);
        }
    };
    let mut skip_prefix: Option<String> = None;
    for (i, p) in props.iter().enumerate() {
        if reserved.contains(&p.name.as_str())
            || used.contains(&i)
            || !matches!(p.kind, Kind::Scalar(_))
        {
            continue;
        }
        let Some(pos) = p.name.rfind('_') else {
            flush(&mut current, &mut groups, &mut encountered);
            continue;
        };
        let (prefix, postfix) = (&p.name[..pos], &p.name.as_bytes()[pos + 1..]);
        if skip_prefix.as_deref() == Some(prefix) {
            continue;
        }
        skip_prefix = None;
        if postfix.len() != 1 {
            flush(&mut current, &mut groups, &mut encountered);
            continue;
        }
        if current.as_ref().is_some_and(|c| c.0 != prefix) {
            flush(&mut current, &mut groups, &mut encountered);
        }
        let ch = postfix[0];
        match &mut current {
            None => {
                if encountered.iter().any(|e| e == prefix) {
                    skip_prefix = Some(prefix.to_string());
                    continue;
                }
                if let Some(cat) = POSTFIXES[0].iter().position(|&c| c == ch) {
                    current = Some((prefix.to_string(), cat, vec![i]));
                }
            }
            Some((_, cat, fields)) => {
                if fields.len() < 4 && POSTFIXES[fields.len()][*cat] == ch {
                    fields.push(i);
                } else {
                    current = None;
                    skip_prefix = Some(prefix.to_string());
                }
            }
        }
    }
    flush(&mut current, &mut groups, &mut encountered);
    groups
}

/// An attribute value as Mitsuba converts it to float: integers normalised and
/// sRGB-decoded.
fn attribute_value(p: &Property, v: f64) -> f32 {
    match p.kind {
        Kind::Scalar(t) if t.is_int() => {
            crate::texture::bitmap::srgb_to_linear((v / t.int_max()) as f32)
        }
        _ => v as f32,
    }
}

/// Fresh attributes for `groups`, with room for `n` elements.
fn new_attributes(groups: &[(String, Vec<usize>)], n: usize) -> Vec<MeshAttribute> {
    groups
        .iter()
        .map(|(name, f)| MeshAttribute {
            name: name.clone(),
            dim: f.len() as u32,
            data: Vec::with_capacity(n * f.len()),
        })
        .collect()
}

fn read_vertices(r: &mut Reader, el: &Element, mesh: &mut Mesh) -> crate::Result<()> {
    let find = |name: &str| {
        el.props
            .iter()
            .position(|p| p.name == name && matches!(p.kind, Kind::Scalar(_)))
    };
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        return Err(Error::parse(
            r.path,
            el.line,
            "\"vertex\" element lacks scalar x, y and z properties",
        ));
    };
    let normals = match (find("nx"), find("ny"), find("nz")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let uv = [("u", "v"), ("texture_u", "texture_v"), ("s", "t")]
        .iter()
        .find_map(|(a, b)| Some([find(a)?, find(b)?]));
    let n = el.count as usize;
    mesh.positions.reserve_exact(n);
    if normals.is_some() {
        mesh.normals.reserve_exact(n);
    }
    if uv.is_some() {
        mesh.uvs.reserve_exact(n);
    }
    let mut reserved = vec!["x", "y", "z", "nx", "ny", "nz"];
    if let Some([u, v]) = uv {
        reserved.extend([el.props[u].name.as_str(), el.props[v].name.as_str()]);
    }
    let groups = attribute_groups(&el.props, "vertex_", &reserved);
    let mut attrs = new_attributes(&groups, n);
    let mut vals = vec![0.0f64; el.props.len()];
    for i in 0..el.count {
        for (k, p) in el.props.iter().enumerate() {
            match p.kind {
                Kind::Scalar(t) => {
                    vals[k] = r.value(t, &format!("vertex {i} property \"{}\"", p.name))?;
                }
                Kind::List { .. } => skip(r, p, "vertex", i)?,
            }
        }
        for (a, (_, fields)) in attrs.iter_mut().zip(&groups) {
            a.data.extend(
                fields
                    .iter()
                    .map(|&f| attribute_value(&el.props[f], vals[f])),
            );
        }
        let v3 = |[a, b, c]: [usize; 3]| Vec3::new(vals[a] as f32, vals[b] as f32, vals[c] as f32);
        mesh.positions.push(v3([x, y, z]));
        if let Some(nidx) = normals {
            mesh.normals.push(v3(nidx));
        }
        if let Some([u, v]) = uv {
            mesh.uvs.push(Vec2::new(vals[u] as f32, vals[v] as f32));
        }
    }
    mesh.attributes.extend(attrs);
    Ok(())
}

fn read_faces(r: &mut Reader, el: &Element, mesh: &mut Mesh) -> crate::Result<()> {
    let Some(list) = el.props.iter().position(|p| {
        (p.name == "vertex_indices" || p.name == "vertex_index")
            && matches!(p.kind, Kind::List { .. })
    }) else {
        return Err(Error::parse(
            r.path,
            el.line,
            "\"face\" element has no vertex_indices/vertex_index list",
        ));
    };
    if let Kind::List { item, .. } = el.props[list].kind
        && !item.is_int()
    {
        return Err(Error::parse(
            r.path,
            el.line,
            "vertex indices must have an integer type",
        ));
    }
    mesh.indices.reserve_exact(el.count as usize);
    let groups = attribute_groups(&el.props, "face_", &[]);
    let mut attrs = new_attributes(&groups, el.count as usize);
    let in_group: Vec<bool> = (0..el.props.len())
        .map(|k| groups.iter().any(|(_, f)| f.contains(&k)))
        .collect();
    let mut vals = vec![0.0f64; el.props.len()];
    let mut poly: Vec<u32> = Vec::new();
    for i in 0..el.count {
        let first_tri = mesh.indices.len();
        for (k, p) in el.props.iter().enumerate() {
            if k != list {
                match p.kind {
                    Kind::Scalar(t) if in_group[k] => {
                        vals[k] = r.value(t, &format!("face {i} property \"{}\"", p.name))?;
                    }
                    _ => skip(r, p, "face", i)?,
                }
                continue;
            }
            let Kind::List { count, item } = p.kind else {
                unreachable!("checked above")
            };
            let what = format!("face {i}");
            let n = list_len(r, count, &what)?;
            if n < 3 {
                return Err(r.err(format!("face {i} has {n} vertices; at least 3 are needed")));
            }
            poly.clear();
            for _ in 0..n {
                let v = r.value(item, &what)?;
                if !(0.0..=u32::MAX as f64).contains(&v) {
                    return Err(r.err(format!("face {i} has an invalid vertex index {v}")));
                }
                poly.push(v as u32);
            }
            for j in 1..n - 1 {
                mesh.indices.push([poly[0], poly[j], poly[j + 1]]);
            }
        }
        // One value per triangle: a fan-triangulated polygon repeats its own.
        for _ in first_tri..mesh.indices.len() {
            for (a, (_, fields)) in attrs.iter_mut().zip(&groups) {
                a.data.extend(
                    fields
                        .iter()
                        .map(|&f| attribute_value(&el.props[f], vals[f])),
                );
            }
        }
    }
    mesh.attributes.extend(attrs);
    Ok(())
}

// ---------------------------------------------------------------- parameters

/// `ply.cpp`'s parameters (besides `filename`, read by the graph walk with the file):
/// `face_normals` false; PLY uvs are not flipped.
pub(crate) fn from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::File {
        obj: false,
        face_normals: p.bool_or("face_normals", false)?,
        flip_tex: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.ply")
    }

    #[test]
    fn ascii_with_quads_normals_and_uvs() {
        let text = "ply\nformat ascii 1.0\ncomment hi\nelement vertex 4\n\
            property float x\nproperty float y\nproperty float z\n\
            property float nx\nproperty float ny\nproperty float nz\n\
            property float s\nproperty float t\n\
            element face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n1 1 0 0 0 1 1 1\n0 1 0 0 0 1 0 1\n4 0 1 2 3\n";
        let m = parse(text.as_bytes(), p()).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.normals[2], Vec3::Z);
        assert_eq!(m.uvs[2], Vec2::new(1.0, 1.0));
    }

    fn binary(big: bool, with_extra: bool) -> Vec<u8> {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let mut h = format!("ply\nformat {fmt} 1.0\nelement vertex 3\n");
        if with_extra {
            h += "property uchar red\n";
        }
        h += "property double z\nproperty float x\nproperty float y\n\
              element face 1\nproperty uchar flags\nproperty list uint8 uint16 vertex_index\nend_header\n";
        let mut b = h.into_bytes();
        for (x, y, z) in [(0f32, 0f32, 5f64), (1.0, 0.0, 5.0), (0.0, 1.0, 5.0)] {
            if with_extra {
                b.push(7);
            }
            if big {
                b.extend(z.to_be_bytes());
                b.extend(x.to_be_bytes());
                b.extend(y.to_be_bytes());
            } else {
                b.extend(z.to_le_bytes());
                b.extend(x.to_le_bytes());
                b.extend(y.to_le_bytes());
            }
        }
        b.push(9);
        b.push(3);
        for i in [0u16, 1, 2] {
            if big {
                b.extend(i.to_be_bytes());
            } else {
                b.extend(i.to_le_bytes());
            }
        }
        b
    }

    #[test]
    fn binary_both_endians_any_property_order() {
        for big in [false, true] {
            let m = parse(&binary(big, true), p()).unwrap();
            assert_eq!(m.positions[1], Vec3::new(1.0, 0.0, 5.0));
            assert_eq!(m.indices, vec![[0, 1, 2]]);
            assert!(m.normals.is_empty() && m.uvs.is_empty());
        }
    }

    #[test]
    fn truncated_binary_is_an_error() {
        let b = binary(false, false);
        let e = parse(&b[..b.len() - 3], p()).unwrap_err().to_string();
        assert!(e.contains("t.ply") && e.contains("truncated"), "{e}");
        let mut extra = binary(false, false);
        extra.push(0);
        let e = parse(&extra, p()).unwrap_err().to_string();
        assert!(e.contains("trailing"), "{e}");
    }

    #[test]
    fn absurd_counts_are_refused_before_allocation() {
        let text = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n\
            property float x\nproperty float y\nproperty float z\nend_header\n";
        let e = parse(text.as_bytes(), p()).unwrap_err().to_string();
        assert!(e.contains("t.ply:3") && e.contains("1000000000000"), "{e}");
    }

    #[test]
    fn index_out_of_range_is_an_error() {
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
            property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
        let e = parse(text.as_bytes(), p()).unwrap_err().to_string();
        assert!(e.contains("references vertex 7"), "{e}");
        let bad = text.replace("0 1 7", "0 1 x");
        let e = parse(bad.as_bytes(), p()).unwrap_err().to_string();
        assert!(e.contains("t.ply:13") && e.contains("\"x\""), "{e}");
    }
}
