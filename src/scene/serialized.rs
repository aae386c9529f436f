//! Mitsuba's `.serialized` mesh format (`src/shapes/serialized.cpp`, format described in
//! its documentation block): little endian; per mesh an uncompressed header
//! (`u16 0x041C`, `u16` version 3 or 4) followed by a zlib stream holding `u32` flags, (v4)
//! a NUL-terminated name, `u64` vertex and face counts, positions, optional normals
//! (`0x0001`), texture coordinates (`0x0002`) and vertex colours (`0x0008`, read and
//! dropped, as Mitsuba does), in single (`0x1000`) or double (`0x2000`) precision, then
//! `u32` triangle indices. Several meshes are concatenated; the file ends with the byte
//! offset of each mesh (`u64` in v4, `u32` in v3) and a `u32` mesh count, which
//! `shape_index` looks up. Flag `0x0010` is documented as "use face normals"; Mitsuba 3.9.1
//! reads past it without acting on it, and so does the loader (see `Parsed::face_normals`).
//!
//! Counts in a header are never trusted for allocation: arrays grow as data actually
//! decompresses, so a lying header ends in a "truncated" error, not a huge allocation.

use super::Mesh;
use super::shapes::Geometry;
use crate::math::{Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use flate2::read::ZlibDecoder;
use std::io::Read;
use std::path::Path;

pub const HEADER: u16 = 0x041C;
pub const FLAG_NORMALS: u32 = 0x0001;
pub const FLAG_TEXCOORDS: u32 = 0x0002;
pub const FLAG_TANGENTS: u32 = 0x0004;
pub const FLAG_COLORS: u32 = 0x0008;
pub const FLAG_FACE_NORMALS: u32 = 0x0010;
pub const FLAG_SINGLE: u32 = 0x1000;
pub const FLAG_DOUBLE: u32 = 0x2000;

/// A parsed mesh in object space, and whether the file sets the face-normals flag
/// (reported only: Mitsuba 3.9.1 ignores it; the shape's `face_normals` parameter counts).
pub struct Parsed {
    pub mesh: Mesh,
    pub face_normals: bool,
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Parses mesh `shape_index` of a serialized file.
pub fn parse(bytes: &[u8], path: &Path, shape_index: u32) -> Result<Parsed, String> {
    let file = path.display();
    let bad = |what: String| format!("serialized file \"{file}\": {what}");
    let version = header(bytes, 0).map_err(&bad)?;
    let start = if shape_index == 0 {
        0
    } else {
        let len = bytes.len();
        let count = u32_at(bytes, len.saturating_sub(4))
            .filter(|_| len >= 8)
            .ok_or_else(|| bad("too short for the end-of-file mesh dictionary".into()))?;
        if shape_index >= count {
            return Err(bad(format!(
                "shape_index {shape_index} is out of range (the file holds {count} meshes, 0..{})",
                count.saturating_sub(1)
            )));
        }
        let k = (count - shape_index) as usize;
        let offset = if version == 4 {
            len.checked_sub(8 * k + 4).and_then(|at| u64_at(bytes, at))
        } else {
            len.checked_sub(4 * (k + 1))
                .and_then(|at| u32_at(bytes, at))
                .map(u64::from)
        };
        let offset = offset.ok_or_else(|| {
            bad(format!(
                "the end-of-file dictionary of {count} meshes does not fit in {len} bytes"
            ))
        })?;
        if offset >= len as u64 {
            return Err(bad(format!(
                "mesh {shape_index} starts at byte {offset}, past the end of the file ({len} bytes)"
            )));
        }
        let off = offset as usize;
        let v = header(bytes, off).map_err(|e| bad(format!("mesh {shape_index}: {e}")))?;
        if v != version {
            return Err(bad(format!(
                "mesh {shape_index} has version {v} but the file has version {version}"
            )));
        }
        off
    };
    let mut z = Reader {
        inner: ZlibDecoder::new(&bytes[start + 4..]),
        what: "",
    };
    let r = read_mesh(&mut z, version, bytes.len() - start - 4)
        .map_err(|e| bad(format!("mesh {shape_index}: {e}")))?;
    Ok(r)
}

/// Checks the header at `at`; returns the version.
fn header(bytes: &[u8], at: usize) -> Result<u16, String> {
    let (Some(format), Some(version)) = (u16_at(bytes, at), u16_at(bytes, at + 2)) else {
        return Err("file too short for the header (format and version)".into());
    };
    if format != HEADER {
        return Err(format!(
            "invalid file format identifier 0x{format:04X} (expected 0x041C)"
        ));
    }
    if version != 3 && version != 4 {
        return Err(format!(
            "incompatible file version {version} (Mitsuba reads versions 3 and 4)"
        ));
    }
    Ok(version)
}

struct Reader<R: Read> {
    inner: R,
    /// What is being read, for truncation messages.
    what: &'static str,
}

impl<R: Read> Reader<R> {
    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut b = [0u8; N];
        self.inner.read_exact(&mut b).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                format!("truncated data while reading {}", self.what)
            } else {
                format!("corrupt compressed data while reading {}: {e}", self.what)
            }
        })?;
        Ok(b)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.bytes::<4>()?))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.bytes::<8>()?))
    }
    fn real(&mut self, double: bool) -> Result<f32, String> {
        Ok(if double {
            f64::from_le_bytes(self.bytes::<8>()?) as f32
        } else {
            f32::from_le_bytes(self.bytes::<4>()?)
        })
    }
}

/// Zlib's best ratio is about 1032:1; a header claiming more data than that bound allows
/// for the compressed bytes left is rejected before anything is read.
const MAX_RATIO: u64 = 1100;

fn read_mesh<R: Read>(
    z: &mut Reader<R>,
    version: u16,
    compressed: usize,
) -> Result<Parsed, String> {
    z.what = "the flags";
    let flags = z.u32()?;
    let known = FLAG_NORMALS
        | FLAG_TEXCOORDS
        | FLAG_TANGENTS
        | FLAG_COLORS
        | FLAG_FACE_NORMALS
        | FLAG_SINGLE
        | FLAG_DOUBLE;
    if flags & !known != 0 {
        return Err(format!("unknown flags 0x{:04X}", flags & !known));
    }
    if flags & FLAG_SINGLE != 0 && flags & FLAG_DOUBLE != 0 {
        return Err("both the single- and the double-precision flag are set".into());
    }
    let double = flags & FLAG_DOUBLE != 0;
    let mut name = Vec::new();
    if version == 4 {
        z.what = "the mesh name";
        loop {
            let [c] = z.bytes::<1>()?;
            if c == 0 {
                break;
            }
            if name.len() >= 4096 {
                return Err("the mesh name is not NUL-terminated within 4096 bytes".into());
            }
            name.push(c);
        }
    }
    z.what = "the vertex and face counts";
    let vc = z.u64()?;
    let fc = z.u64()?;
    if vc > u32::MAX as u64 {
        return Err(format!(
            "{vc} vertices exceed what 32-bit indices address (Mitsuba's limit)"
        ));
    }
    let fs: u64 = if double { 8 } else { 4 };
    let per_vertex = 3
        + 3 * u64::from(flags & FLAG_NORMALS != 0)
        + 2 * u64::from(flags & FLAG_TEXCOORDS != 0)
        + 3 * u64::from(flags & FLAG_COLORS != 0);
    let need = vc
        .checked_mul(per_vertex * fs)
        .and_then(|v| fc.checked_mul(12).and_then(|f| v.checked_add(f)));
    let limit = MAX_RATIO.saturating_mul(compressed as u64);
    match need {
        Some(n) if n <= limit => {}
        _ => {
            return Err(format!(
                "the header claims {vc} vertices and {fc} triangles, more data than {compressed} \
                 compressed bytes can hold"
            ));
        }
    }
    // Reserve at most 1 Mi elements up front; beyond that, vectors grow with real data.
    let cap = |n: u64| n.min(1 << 20) as usize;
    let vec3s = |z: &mut Reader<R>, what: &'static str| -> Result<Vec<Vec3>, String> {
        z.what = what;
        let mut v = Vec::with_capacity(cap(vc));
        for _ in 0..vc {
            v.push(Vec3::new(z.real(double)?, z.real(double)?, z.real(double)?));
        }
        Ok(v)
    };
    let positions = vec3s(z, "the vertex positions")?;
    let normals = if flags & FLAG_NORMALS != 0 {
        vec3s(z, "the vertex normals")?
    } else {
        Vec::new()
    };
    let mut uvs = Vec::new();
    if flags & FLAG_TEXCOORDS != 0 {
        z.what = "the texture coordinates";
        uvs.reserve(cap(vc));
        for _ in 0..vc {
            uvs.push(Vec2::new(z.real(double)?, z.real(double)?));
        }
    }
    if flags & FLAG_COLORS != 0 {
        // Mitsuba skips vertex colours as well.
        vec3s(z, "the vertex colours")?;
    }
    z.what = "the triangle indices";
    let mut indices = Vec::with_capacity(cap(fc));
    for f in 0..fc {
        let t = [z.u32()?, z.u32()?, z.u32()?];
        if let Some(&i) = t.iter().find(|&&i| i as u64 >= vc) {
            return Err(format!(
                "triangle {f} has vertex index {i}, but there are {vc} vertices"
            ));
        }
        indices.push(t);
    }
    if positions.iter().any(|p| !p.is_finite()) {
        return Err("non-finite vertex position".into());
    }
    Ok(Parsed {
        mesh: Mesh {
            name: String::from_utf8_lossy(&name).into_owned(),
            positions,
            normals,
            uvs,
            indices,
            ..Mesh::default()
        },
        face_normals: flags & FLAG_FACE_NORMALS != 0,
    })
}

/// One mesh to write with [`write`] (what `gen-scenes` and the tests use).
pub struct WriteMesh<'a> {
    pub name: &'a str,
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
    pub uvs: &'a [Vec2],
    pub colors: &'a [Vec3],
    pub indices: &'a [[u32; 3]],
    pub face_normals: bool,
    pub double: bool,
}

/// Writes meshes in Mitsuba's serialized format, version 3 or 4, with the end-of-file
/// dictionary.
pub fn write(meshes: &[WriteMesh], version: u16) -> Vec<u8> {
    use flate2::{Compression, write::ZlibEncoder};
    use std::io::Write;
    assert!(version == 3 || version == 4);
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for m in meshes {
        offsets.push(out.len() as u64);
        out.extend_from_slice(&HEADER.to_le_bytes());
        out.extend_from_slice(&version.to_le_bytes());
        let mut flags = if m.double { FLAG_DOUBLE } else { FLAG_SINGLE };
        if !m.normals.is_empty() {
            flags |= FLAG_NORMALS;
        }
        if !m.uvs.is_empty() {
            flags |= FLAG_TEXCOORDS;
        }
        if !m.colors.is_empty() {
            flags |= FLAG_COLORS;
        }
        if m.face_normals {
            flags |= FLAG_FACE_NORMALS;
        }
        let mut raw = Vec::new();
        raw.extend_from_slice(&flags.to_le_bytes());
        if version == 4 {
            raw.extend_from_slice(m.name.as_bytes());
            raw.push(0);
        }
        raw.extend_from_slice(&(m.positions.len() as u64).to_le_bytes());
        raw.extend_from_slice(&(m.indices.len() as u64).to_le_bytes());
        let real = |raw: &mut Vec<u8>, v: f32| {
            if m.double {
                raw.extend_from_slice(&(v as f64).to_le_bytes());
            } else {
                raw.extend_from_slice(&v.to_le_bytes());
            }
        };
        for arr in [m.positions, m.normals] {
            for p in arr {
                for c in p.to_array() {
                    real(&mut raw, c);
                }
            }
        }
        for t in m.uvs {
            real(&mut raw, t.x);
            real(&mut raw, t.y);
        }
        for c in m.colors {
            for v in c.to_array() {
                real(&mut raw, v);
            }
        }
        for t in m.indices {
            for i in t {
                raw.extend_from_slice(&i.to_le_bytes());
            }
        }
        let mut enc = ZlibEncoder::new(Vec::new(), Compression::default());
        enc.write_all(&raw).expect("writing to memory");
        out.extend_from_slice(&enc.finish().expect("writing to memory"));
    }
    for &o in &offsets {
        if version == 4 {
            out.extend_from_slice(&o.to_le_bytes());
        } else {
            out.extend_from_slice(&(o as u32).to_le_bytes());
        }
    }
    out.extend_from_slice(&(meshes.len() as u32).to_le_bytes());
    out
}

// ---------------------------------------------------------------- parameters

/// `serialized.cpp`'s parameters (besides `filename`, read by the graph walk with the
/// file): `shape_index` 0, `face_normals` false.
pub(crate) fn from_props(_: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Geometry> {
    Ok(Geometry::Serialized {
        face_normals: p.bool_or("face_normals", false)?,
        shape_index: {
            let i = p.int_or("shape_index", 0)?;
            u32::try_from(i)
                .map_err(|_| p.err(format!("shape_index = {i} must be non-negative")))?
        },
    })
}
