//! The image formats Mitsuba 3 reads besides PNG, JPEG and OpenEXR (`src/core/bitmap.cpp`):
//! Radiance RGBE (`.hdr`/`.rgbe`, flat and run-length encoded), portable float map
//! (`.pfm`), Windows bitmap (`.bmp`) and Truevision TGA (`.tga`).
//!
//! RGBE, BMP and TGA go through the maintained `image` crate (only its `hdr`, `bmp` and
//! `tga` decoders are built); PFM is a header and raw floats, read here. RGBE and PFM are
//! linear floats (RGBE as Mitsuba's `rgbe_to_float`: mantissa · 2^(e − 136), no rounding
//! offset, which is also the `image` crate's rule); BMP and TGA are 8-bit and, like an
//! 8-bit PNG, sRGB-encoded unless the caller wants the raw values. Every header's size is
//! checked against [`MAX_TEXELS`] and against what the file's bytes can hold before the
//! pixel buffer exists, as the PNG and EXR readers do.

use super::bitmap::{MAX_TEXELS, srgb_to_linear};
use crate::error::{Error, Result};
use crate::math::{Rgb, Vec3};
use std::path::Path;

/// Refuses a `width × height` header beyond [`MAX_TEXELS`] or beyond `max` pixels.
fn check(path: &Path, width: u64, height: u64, max: u64) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::format(path, "image has zero size"));
    }
    if width.saturating_mul(height) > max.min(MAX_TEXELS) {
        return Err(Error::format(
            path,
            format!(
                "image header claims {width} × {height} pixels; at most {} pixels are accepted \
                 (at most {MAX_TEXELS}, and no more than the file's size can encode)",
                max.min(MAX_TEXELS)
            ),
        ));
    }
    Ok(())
}

/// A Radiance RGBE file: linear RGB, top row first.
pub fn decode_hdr(bytes: &[u8], path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    let bad = |e: image::ImageError| {
        Error::format(
            path,
            format!("not a readable Radiance RGBE (.hdr) image: {e}"),
        )
    };
    let dec = image::codecs::hdr::HdrDecoder::new(std::io::Cursor::new(bytes)).map_err(bad)?;
    let m = dec.metadata();
    // Run-length encoding packs at most 127 equal bytes into 2 (one per channel run), so
    // a pixel costs at least 4·2/127 bytes: a header claiming more is a lie.
    check(
        path,
        m.width as u64,
        m.height as u64,
        bytes.len() as u64 * 16 + 65_536,
    )?;
    let px = dec.read_image_hdr().map_err(bad)?;
    Ok((
        m.width,
        m.height,
        px.into_iter()
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect(),
    ))
}

/// A portable float map (`PF` colour, `Pf` greyscale; a negative scale means little-endian
/// floats). Rows are stored bottom to top; returned top row first, as Mitsuba flips them.
pub fn decode_pfm(bytes: &[u8], path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    let bad = |m: String| Error::format(path, format!("not a readable PFM image: {m}"));
    // Header: three whitespace-separated tokens after the magic, then one whitespace byte.
    let mut pos = 0;
    let token = |pos: &mut usize| -> Option<String> {
        while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (*pos > start && *pos - start < 32)
            .then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos).ok_or_else(|| bad("empty file".into()))?;
    let channels = match magic.as_str() {
        "PF" => 3,
        "Pf" => 1,
        m => return Err(bad(format!("magic \"{m}\", expected \"PF\" or \"Pf\""))),
    };
    let mut num = |what: &str| -> Result<String> {
        token(&mut pos).ok_or_else(|| bad(format!("missing {what} in the header")))
    };
    let (w, h, s) = (num("width")?, num("height")?, num("scale")?);
    let width: u32 = w
        .parse()
        .map_err(|_| bad(format!("width \"{w}\" is not an integer")))?;
    let height: u32 = h
        .parse()
        .map_err(|_| bad(format!("height \"{h}\" is not an integer")))?;
    let scale: f32 = s
        .parse()
        .map_err(|_| bad(format!("scale \"{s}\" is not a number")))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(bad(format!("scale {scale} must be a non-zero number")));
    }
    pos += 1; // the single whitespace byte ending the header
    let data = bytes.get(pos..).unwrap_or_default();
    check(
        path,
        width as u64,
        height as u64,
        (data.len() / (4 * channels)) as u64,
    )?;
    let (w, h) = (width as usize, height as usize);
    let need = w * h * channels * 4;
    if data.len() < need {
        return Err(bad(format!(
            "{w} × {h} × {channels} floats need {need} bytes, the file has {}",
            data.len()
        )));
    }
    let little = scale < 0.0;
    let f = |i: usize| {
        let b = [
            data[4 * i],
            data[4 * i + 1],
            data[4 * i + 2],
            data[4 * i + 3],
        ];
        if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut out = Vec::with_capacity(w * h);
    for row in (0..h).rev() {
        for x in 0..w {
            let i = (row * w + x) * channels;
            out.push(if channels == 3 {
                Vec3::new(f(i), f(i + 1), f(i + 2))
            } else {
                Vec3::splat(f(i))
            });
        }
    }
    Ok((width, height, out))
}

/// The 8-bit formats through `image`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ldr {
    Bmp,
    Tga,
}

/// A BMP or TGA file as RGB in [0, 1]: sRGB-decoded unless `raw` (alpha is ignored, grey
/// is replicated), top row first.
pub fn decode_ldr(
    bytes: &[u8],
    path: &Path,
    format: Ldr,
    raw: bool,
) -> Result<(u32, u32, Vec<Rgb>)> {
    let (fmt, name) = match format {
        Ldr::Bmp => (image::ImageFormat::Bmp, "BMP"),
        Ldr::Tga => (image::ImageFormat::Tga, "TGA"),
    };
    let bad =
        |e: image::ImageError| Error::format(path, format!("not a readable {name} image: {e}"));
    let reader = || image::io::Reader::with_format(std::io::Cursor::new(bytes), fmt);
    let (width, height) = reader().into_dimensions().map_err(bad)?;
    // BMP and TGA run-length encodings pack at most 256 (BMP) or 128 (TGA) pixels into 2
    // to 5 bytes; more than 256 pixels per byte of file is a lying header.
    check(
        path,
        width as u64,
        height as u64,
        bytes.len() as u64 * 256 + 65_536,
    )?;
    let img = reader().decode().map_err(bad)?.into_rgb8();
    let decode = |v: u8| {
        let x = v as f32 / 255.0;
        if raw { x } else { srgb_to_linear(x) }
    };
    Ok((
        width,
        height,
        img.pixels()
            .map(|p| Vec3::new(decode(p[0]), decode(p[1]), decode(p[2])))
            .collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pfm(magic: &str, w: u32, h: u32, scale: f32, vals: &[f32]) -> Vec<u8> {
        let mut b = format!("{magic}\n{w} {h}\n{scale}\n").into_bytes();
        for v in vals {
            if scale < 0.0 {
                b.extend_from_slice(&v.to_le_bytes());
            } else {
                b.extend_from_slice(&v.to_be_bytes());
            }
        }
        b
    }

    /// PFM rows are bottom-up on disk; both byte orders and greyscale read back exactly.
    #[test]
    fn pfm_round_trip() {
        let p = Path::new("t.pfm");
        let vals = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        for scale in [-1.0f32, 1.0] {
            let (w, h, px) = decode_pfm(&pfm("PF", 1, 2, scale, &vals), p).unwrap();
            assert_eq!((w, h), (1, 2));
            assert_eq!(px, vec![Vec3::new(4.0, 5.0, 6.0), Vec3::new(1.0, 2.0, 3.0)]);
        }
        let (_, _, px) = decode_pfm(&pfm("Pf", 2, 1, -1.0, &[0.25, 8.0]), p).unwrap();
        assert_eq!(px, vec![Vec3::splat(0.25), Vec3::splat(8.0)]);
        let e = decode_pfm(&pfm("PF", 100, 100, -1.0, &vals), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most"), "{e}");
        let e = decode_pfm(b"P6\n1 1\n255\n", p).unwrap_err().to_string();
        assert!(e.contains("magic"), "{e}");
    }
}
