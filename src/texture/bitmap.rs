//! Mitsuba 3's `bitmap` texture (`src/textures/bitmap.cpp` over Dr.Jit's `dr::Texture`):
//! loading, sRGB decoding, and the uv → texel lookup.
//!
//! Conventions matched:
//! * uv `(0, 0)` is the **top-left** corner of the image (first row of the file); Mitsuba's
//!   bitmap does no v flip — the flip lives in the mesh loaders (`flip_tex_coords` for OBJ).
//! * Bilinear: `p = uv · res − 0.5`, texels `⌊p⌋` and `⌊p⌋ + 1`, weights `p − ⌊p⌋`
//!   (texel centres at half-integers); nearest: texel `⌊uv · res⌋`. The integer texel
//!   coordinates are then wrapped (repeat / mirror / clamp as `dr::Texture`).
//! * 8- and 16-bit images are decoded with the sRGB curve unless `raw`. Mitsuba 3.9.1 keeps
//!   8-bit data as `uint8` texels and decodes them to f32 at lookup, so 8-bit PNG and JPEG
//!   texels are exact f32 decodes; 16-bit images it stores as FP16 after decoding, so those
//!   texels are rounded to f16 (both measured with `mi.load_dict({'type': 'bitmap', …})`,
//!   `scalar_rgb` and `llvm_ad_rgb`: 8-bit texels equal the f64 curve to 10⁻⁷, 16-bit ones
//!   its f16 rounding). Float EXRs stay linear f32.
//! * Alpha is dropped (`Bitmap::convert` to RGB); grey images broadcast to RGB.

use super::{BitmapOptions, TexFilter, WrapMode};
use crate::error::{Error, Result};
use crate::math::{Rgb, Vec2, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;
use crate::texture::Bitmap;
use std::path::Path;

/// Mitsuba's `srgb_to_linear` (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Rounds to the nearest IEEE half float, as storing a texel in FP16 does.
#[inline]
fn to_f16(x: f32) -> f32 {
    half::f16::from_f32(x).to_f32()
}

/// Largest texture accepted, in texels (16 384 × 16 384): Mitsuba sets no limit, but a
/// texture beyond this would take over 3 GiB as RGB f32, and a corrupt or hostile header
/// must be an error before the allocation, not an out-of-memory abort.
pub const MAX_TEXELS: u64 = 1 << 28;

/// The image formats Mitsuba reads, by file extension.
const FORMATS: &str = ".png, .jpg/.jpeg, .exr, .hdr/.rgbe, .pfm, .bmp or .tga";

/// The lower-case extension of `path`, checked against [`FORMATS`].
fn format_of(path: &Path) -> Result<String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" | "exr" | "jpg" | "jpeg" | "hdr" | "rgbe" | "pfm" | "bmp" | "tga" => Ok(ext),
        _ => Err(Error::format(
            path,
            format!("unsupported bitmap format \".{ext}\" (expected {FORMATS})"),
        )),
    }
}

/// Decodes any supported format to RGB: 8-bit formats sRGB-decoded unless `raw`, float
/// formats (EXR, RGBE, PFM) as stored.
fn decode_rgb(ext: &str, bytes: &[u8], path: &Path, raw: bool) -> Result<(u32, u32, Vec<Rgb>)> {
    use super::image_formats::{Ldr, decode_hdr, decode_ldr, decode_pfm};
    match ext {
        "png" => load_png(bytes, path, raw),
        "jpg" | "jpeg" => load_jpeg(bytes, path, raw),
        "hdr" | "rgbe" => decode_hdr(bytes, path),
        "pfm" => decode_pfm(bytes, path),
        "bmp" => decode_ldr(bytes, path, Ldr::Bmp, raw),
        "tga" => decode_ldr(bytes, path, Ldr::Tga, raw),
        _ => decode_exr_rgb(bytes, path),
    }
}

/// Loads any format Mitsuba reads ([`FORMATS`], by extension) into a [`Bitmap`].
pub fn load(path: &Path, options: BitmapOptions) -> Result<Bitmap> {
    let ext = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (width, height, pixels) = decode_rgb(&ext, &bytes, path, options.raw)?;
    finish(path, width, height, pixels, options)
}

/// Loads any supported image as linear RGB (8-bit formats sRGB-decoded, as Mitsuba's
/// `envmap` converts its bitmap), top row first: the environment map's reader.
pub fn load_linear_rgb(path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    let ext = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_rgb(&ext, &bytes, path, false)
}

/// A JPEG file's bytes as a [`Bitmap`]; `path` only names the file in messages.
pub fn decode_jpeg(bytes: &[u8], path: &Path, options: BitmapOptions) -> Result<Bitmap> {
    let (width, height, pixels) = load_jpeg(bytes, path, options.raw)?;
    finish(path, width, height, pixels, options)
}

/// A PNG file's bytes as a [`Bitmap`]; `path` only names the file in messages.
pub fn decode_png(bytes: &[u8], path: &Path, options: BitmapOptions) -> Result<Bitmap> {
    let (width, height, pixels) = load_png(bytes, path, options.raw)?;
    finish(path, width, height, pixels, options)
}

/// An OpenEXR file's bytes as a [`Bitmap`]; `path` only names the file in messages.
pub fn decode_exr(bytes: &[u8], path: &Path, options: BitmapOptions) -> Result<Bitmap> {
    let (width, height, pixels) = decode_exr_rgb(bytes, path)?;
    finish(path, width, height, pixels, options)
}

fn finish(
    path: &Path,
    width: u32,
    height: u32,
    pixels: Vec<Rgb>,
    options: BitmapOptions,
) -> Result<Bitmap> {
    if width == 0 || height == 0 {
        return Err(Error::format(path, "image has zero size"));
    }
    // A NaN or infinite texel would poison every path that reads it; Mitsuba loads it
    // silently, ptlab refuses the file.
    if let Some(i) = pixels.iter().position(|p| !p.is_finite()) {
        return Err(Error::format(
            path,
            format!(
                "texel ({}, {}) is {:?}: expected finite texel values",
                i % width as usize,
                i / width as usize,
                pixels[i].to_array()
            ),
        ));
    }
    Ok(Bitmap {
        width,
        height,
        pixels,
        options,
    })
}

/// Refuses images larger than [`MAX_TEXELS`] before anything is allocated for them.
fn check_size(path: &Path, width: u64, height: u64) -> Result<()> {
    check_texels(path, width, height, MAX_TEXELS)
}

/// Refuses images of more than `max` texels before anything is allocated for them.
fn check_texels(path: &Path, width: u64, height: u64, max: u64) -> Result<()> {
    if width.saturating_mul(height) > max {
        return Err(Error::format(
            path,
            format!(
                "image header claims {width} × {height} pixels; at most {max} pixels are \
                 accepted (at most {MAX_TEXELS}, and no more than the file's size can encode)"
            ),
        ));
    }
    Ok(())
}

/// Deflate expands at most about 1032:1 (a 258-byte match coded in 2 bits, RFC 1951), so
/// a PNG whose scanlines need more than 1032 bytes per byte of file has a lying header;
/// refusing it here keeps a few-hundred-byte file from making the decoder allocate and
/// zero gigabytes (the fault the EXR reader had). Counting the scanlines' bytes rather
/// than pixels leaves 1-bit images, which pack 8 pixels a byte, their full size.
fn check_png_stream(path: &Path, raw_bytes: u64, file_bytes: u64) -> Result<()> {
    let max = file_bytes.saturating_mul(1032).saturating_add(65_536);
    if raw_bytes > max {
        return Err(Error::format(
            path,
            format!(
                "PNG header claims {raw_bytes} bytes of scanlines, but a {file_bytes}-byte \
                 file can inflate to at most {max}: expected a header that matches the data"
            ),
        ));
    }
    Ok(())
}

fn load_png(bytes: &[u8], path: &Path, raw: bool) -> Result<(u32, u32, Vec<Rgb>)> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // Palette → RGB(A), low bit depths → 8 bit, tRNS → alpha.
    decoder.set_transformations(png::Transformations::EXPAND);
    let bad = |e: png::DecodingError| Error::format(path, format!("not a readable PNG: {e}"));
    let mut reader = decoder.read_info().map_err(bad)?;
    {
        let info = reader.info();
        check_size(path, info.width as u64, info.height as u64)?;
        check_png_stream(path, info.raw_bytes() as u64, bytes.len() as u64)?;
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| Error::format(path, "PNG too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(bad)?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(Error::format(path, "PNG palette was not expanded")),
    };
    let (bytes, max) = match info.bit_depth {
        png::BitDepth::Eight => (1, 255.0f32),
        png::BitDepth::Sixteen => (2, 65535.0f32),
        d => {
            return Err(Error::format(
                path,
                format!("unexpected PNG bit depth {d:?}"),
            ));
        }
    };
    let (w, h) = (info.width as usize, info.height as usize);
    let decode = |v: f32| {
        let v = v / max;
        let lin = if raw { v } else { srgb_to_linear(v) };
        if bytes == 1 { lin } else { to_f16(lin) }
    };
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buf[y * info.line_size..];
        for x in 0..w {
            let sample = |c: usize| -> f32 {
                let i = (x * channels + c) * bytes;
                if bytes == 1 {
                    row[i] as f32
                } else {
                    u16::from_be_bytes([row[i], row[i + 1]]) as f32
                }
            };
            pixels.push(if channels < 3 {
                Vec3::splat(decode(sample(0)))
            } else {
                Vec3::new(decode(sample(0)), decode(sample(1)), decode(sample(2)))
            });
        }
    }
    Ok((info.width, info.height, pixels))
}

/// Baseline and progressive JPEG (greyscale, YCbCr or CMYK → RGB by `jpeg-decoder`, which
/// upsamples chroma like libjpeg's default "fancy" upsampling). Mitsuba reads JPEG through
/// libjpeg as 8-bit sRGB, so the texels get the same sRGB decoding as an 8-bit PNG.
/// `path` only names the file in messages.
fn load_jpeg(bytes: &[u8], path: &Path, raw: bool) -> Result<(u32, u32, Vec<Rgb>)> {
    let mut decoder = jpeg_decoder::Decoder::new(std::io::Cursor::new(bytes));
    let bad = |e: jpeg_decoder::Error| Error::format(path, format!("not a readable JPEG: {e}"));
    // The frame header's size is checked before the decoder allocates for it.
    decoder.read_info().map_err(bad)?;
    if let Some(info) = decoder.info() {
        check_size(path, info.width as u64, info.height as u64)?;
    }
    let data = decoder.decode().map_err(bad)?;
    let info = decoder
        .info()
        .ok_or_else(|| Error::format(path, "JPEG without a frame header"))?;
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = match info.pixel_format {
        jpeg_decoder::PixelFormat::L8 => 1,
        jpeg_decoder::PixelFormat::RGB24 => 3,
        f => {
            return Err(Error::format(
                path,
                format!("unsupported JPEG pixel format {f:?} (expected 8-bit greyscale or colour)"),
            ));
        }
    };
    if data.len() < w * h * channels {
        return Err(Error::format(path, "truncated JPEG image data"));
    }
    let decode = |v: u8| {
        let v = v as f32 / 255.0;
        if raw { v } else { srgb_to_linear(v) }
    };
    let pixels = data
        .chunks_exact(channels)
        .take(w * h)
        .map(|px| {
            if channels == 1 {
                Vec3::splat(decode(px[0]))
            } else {
                Vec3::new(decode(px[0]), decode(px[1]), decode(px[2]))
            }
        })
        .collect();
    Ok((info.width as u32, info.height as u32, pixels))
}

/// Reads the first RGB(A) layer of an EXR file (any channel order, f16/f32/u32 samples),
/// top row first; alpha is ignored.
pub fn load_exr_rgb(path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_exr_rgb(&bytes, path)
}

/// [`load_exr_rgb`] on the file's bytes; `path` only names the file in messages. The
/// header's data window is checked against [`MAX_TEXELS`] before the pixel buffer exists.
pub fn decode_exr_rgb(bytes: &[u8], path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    let bad = |e: exr::error::Error| {
        Error::format(path, format!("not a readable RGB(A) OpenEXR image: {e}"))
    };
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).map_err(bad)?;
    // No codec the exr crate decodes (RLE, ZIP, PIZ, PXR24, B44) packs more than a few
    // hundred texels into one byte (deflate's ratio peaks near 1032:1 and a texel is ≥ 6
    // bytes), so a header claiming more than 1024 texels per byte of file is a lie, and
    // is refused before its buffer is zeroed (a 583-byte fuzzed file asked for 2^28).
    let max_texels = MAX_TEXELS.min(bytes.len() as u64 * 1024 + 65_536);
    for header in &meta.headers {
        let size = header.layer_size;
        check_texels(path, size.width() as u64, size.height() as u64, max_texels)?;
    }
    // The reader parses the headers again and may not see the sizes the pre-check saw (a
    // fuzzed 583-byte file — `fuzz/regressions/exr_texture/` — passed it and then asked
    // for a 10^9-texel buffer), so the size is checked where the buffer is made, too; an
    // oversized layer gets no buffer and is refused after the read.
    struct Px {
        w: usize,
        h: usize,
        data: Vec<Rgb>,
    }
    use exr::prelude::ReadChannels;
    use exr::prelude::ReadLayers;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |res, _| {
                let (w, h) = (res.width(), res.height());
                let fits = (w as u64).saturating_mul(h as u64) <= max_texels;
                Px {
                    w,
                    h,
                    data: if fits {
                        vec![Rgb::ZERO; w * h]
                    } else {
                        Vec::new()
                    },
                }
            },
            |px: &mut Px, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                if let Some(p) = px.data.get_mut(pos.y() * px.w + pos.x()) {
                    *p = Vec3::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(bad)?;
    let px = image.layer_data.channel_data.pixels;
    if px.data.len() != px.w * px.h {
        check_texels(path, px.w as u64, px.h as u64, max_texels)?;
    }
    let (w, h) = (u32::try_from(px.w), u32::try_from(px.h));
    match (w, h) {
        (Ok(w), Ok(h)) if px.data.len() == px.w * px.h => Ok((w, h, px.data)),
        _ => Err(Error::format(
            path,
            format!("image of {} × {} pixels cannot be read", px.w, px.h),
        )),
    }
}

/// `dr::Texture`'s integer wrap of a texel coordinate into `[0, n)`.
#[inline]
fn wrap(i: i32, n: i32, mode: WrapMode) -> i32 {
    match mode {
        WrapMode::Clamp => i.clamp(0, n - 1),
        WrapMode::Repeat => i.rem_euclid(n),
        WrapMode::Mirror => {
            let v = i.rem_euclid(2 * n);
            if v >= n { 2 * n - v - 1 } else { v }
        }
    }
}

#[inline]
fn texel(b: &Bitmap, x: i32, y: i32) -> Rgb {
    let (w, h) = (b.width as i32, b.height as i32);
    let x = wrap(x, w, b.options.wrap);
    let y = wrap(y, h, b.options.wrap);
    b.pixels[(y * w + x) as usize]
}

/// Texture value at surface uv (after `to_uv`).
#[inline]
pub fn eval(b: &Bitmap, uv: Vec2) -> Rgb {
    let uv = b.options.to_uv.transform_point2(uv);
    let res = Vec2::new(b.width as f32, b.height as f32);
    match b.options.filter {
        TexFilter::Nearest => {
            let p = (uv * res).floor();
            texel(b, p.x as i32, p.y as i32)
        }
        TexFilter::Bilinear => {
            let p = uv * res - Vec2::splat(0.5);
            let f = p.floor();
            let (x, y) = (f.x as i32, f.y as i32);
            let w1 = p - f;
            let w0 = Vec2::ONE - w1;
            let v00 = texel(b, x, y);
            let v10 = texel(b, x + 1, y);
            let v01 = texel(b, x, y + 1);
            let v11 = texel(b, x + 1, y + 1);
            let v0 = v00 * w0.x + v10 * w1.x;
            let v1 = v01 * w0.x + v11 * w1.x;
            v0 * w0.y + v1 * w1.y
        }
    }
}

/// Mitsuba's `BitmapTexture::eval_1_grad` (`bitmap.cpp`): the derivative of the bilinear
/// interpolation of texel luminances with respect to the pixel coordinates, taken to uv
/// through the transpose of `to_uv`'s linear part and scaled by the resolution per axis —
/// in that order, as Mitsuba writes it (the exact chain rule would scale before the
/// transpose; the two differ only for a `to_uv` that mixes u and v on a non-square
/// image). Nearest-neighbour lookups are piecewise constant: zero.
#[inline]
pub fn eval_1_grad(b: &Bitmap, uv: Vec2) -> Vec2 {
    if b.options.filter == TexFilter::Nearest {
        return Vec2::ZERO;
    }
    let m = &b.options.to_uv;
    let uv = m.transform_point2(uv);
    let res = Vec2::new(b.width as f32, b.height as f32);
    let p = uv * res - Vec2::splat(0.5);
    let f = p.floor();
    let (x, y) = (f.x as i32, f.y as i32);
    let w1 = p - f;
    let w0 = Vec2::ONE - w1;
    let lum = |dx, dy| crate::math::luminance(texel(b, x + dx, y + dy));
    let (f00, f10, f01, f11) = (lum(0, 0), lum(1, 0), lum(0, 1), lum(1, 1));
    let dfx = w0.y * (f10 - f00) + w1.y * (f11 - f01);
    let dfy = w0.x * (f01 - f00) + w1.x * (f11 - f10);
    // glam is column-major: entry (row r, column c) is `col(c)[r]`.
    let dfu = m.x_axis.x * dfx + m.x_axis.y * dfy;
    let dfv = m.y_axis.x * dfx + m.y_axis.y * dfy;
    res * Vec2::new(dfu, dfv)
}

/// Largest channel over all texels.
pub fn max_value(b: &Bitmap) -> f32 {
    b.pixels.iter().fold(0.0f32, |m, p| m.max(p.max_element()))
}

// ---------------------------------------------------------------- parameters

/// `bitmap.cpp`'s parameters: `filename` (required), `raw` false, `filter_type`
/// bilinear|nearest, `wrap_mode` repeat|mirror|clamp, `to_uv`. Unknown parameters are
/// reported before the image is decoded.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Texture> {
    let raw = p.bool_or("raw", false)?;
    let filter = match p.string("filter_type")? {
        None => TexFilter::Bilinear,
        Some(("bilinear", _)) => TexFilter::Bilinear,
        Some(("nearest", _)) => TexFilter::Nearest,
        Some((f, prop)) => {
            return Err(p.err_at(
                prop,
                format!("invalid filter_type \"{f}\", must be \"bilinear\" or \"nearest\""),
            ));
        }
    };
    let wrap = match p.string("wrap_mode")? {
        None => WrapMode::Repeat,
        Some(("repeat", _)) => WrapMode::Repeat,
        Some(("mirror", _)) => WrapMode::Mirror,
        Some(("clamp", _)) => WrapMode::Clamp,
        Some((w, prop)) => {
            return Err(p.err_at(
                prop,
                format!("invalid wrap_mode \"{w}\", must be \"repeat\", \"mirror\" or \"clamp\""),
            ));
        }
    };
    let to_uv = super::to_uv_param(p)?;
    let (path, _) = b.filename(p)?;
    p.finish(b.graph())?;
    let options = BitmapOptions {
        raw,
        filter,
        wrap,
        to_uv,
    };
    super::Texture::load_bitmap(&path, options)
        .map_err(|e| p.err(format!("cannot load \"{}\": {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PNG whose header claims 16384² RGBA pixels (2²⁸, within `MAX_TEXELS`) over a
    /// 20-byte IDAT: refused for its size before any buffer exists.
    #[test]
    fn png_with_lying_header_is_refused_before_allocation() {
        let mut file = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut file, 16_384, 16_384);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().unwrap();
            w.write_chunk(
                png::chunk::IDAT,
                &[
                    0x78, 0x9c, 0x63, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1,
                ],
            )
            .unwrap();
            std::mem::forget(w);
        }
        let t = std::time::Instant::now();
        let e = match decode_png(&file, Path::new("lie.png"), BitmapOptions::default()) {
            Ok(_) => panic!("a lying PNG header must be an error"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("lie.png") && e.contains("scanlines"), "{e}");
        // Far below what zeroing the claimed 1 GiB would take; generous for a loaded machine.
        assert!(t.elapsed().as_secs() < 5);
    }

    /// A legitimate 1-bit PNG packs 8 pixels per byte and compresses well: a 4096² blank
    /// image (a few kB of file) still loads.
    #[test]
    fn highly_compressed_one_bit_png_still_loads() {
        let (w, h) = (4096u32, 4096u32);
        let mut file = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut file, w, h);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::One);
            enc.set_compression(png::Compression::High);
            let mut wr = enc.write_header().unwrap();
            wr.write_image_data(&vec![0u8; (w as usize / 8) * h as usize])
                .unwrap();
        }
        let b = decode_png(&file, Path::new("blank.png"), BitmapOptions::default()).unwrap();
        assert_eq!((b.width, b.height), (w, h));
        assert!(b.pixels.iter().all(|p| *p == Rgb::ZERO));
    }
}
