//! 8-bit sRGB PNG previews (not data: the EXR is the result).

use crate::{Error, Result};
use std::path::Path;

/// The sRGB transfer function (IEC 61966-2-1), from linear to encoded.
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Writes 8-bit RGB, row-major; atomically.
pub fn write_rgb8(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<()> {
    crate::film::write_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(path, e))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc
            .write_header()
            .map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))?;
        w.write_image_data(data)
            .map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))?;
        w.finish()
            .map_err(|e| Error::format(path, format!("cannot write PNG: {e}")))
    })
}

/// Linear radiance → clamped sRGB preview, scaled by `exposure` (a factor, 1 = none).
pub fn write_preview(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
    exposure: f32,
) -> Result<()> {
    let data: Vec<u8> = pixels
        .iter()
        .flat_map(|p| {
            p.map(|v| (linear_to_srgb((v * exposure).clamp(0.0, 1.0)) * 255.0 + 0.5) as u8)
        })
        .collect();
    write_rgb8(path, width, height, &data)
}
