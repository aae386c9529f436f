//! Textures (Mitsuba's `rgb` constants, `bitmap`, `checkerboard`).
//!
//! INTERFACE — the variants and signatures are fixed; the bodies are the texture work's.

use crate::math::{Mat3, Rgb, Vec2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Mitsuba `bitmap`'s `filter_type`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TexFilter {
    Bilinear,
    Nearest,
}

/// Mitsuba `bitmap`'s `wrap_mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WrapMode {
    Repeat,
    Mirror,
    Clamp,
}

/// Options of Mitsuba's `bitmap` texture.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct BitmapOptions {
    /// `raw`: skip sRGB → linear decoding of 8-bit images.
    pub raw: bool,
    pub filter: TexFilter,
    pub wrap: WrapMode,
    /// `to_uv`: affine transform applied to uv before lookup (2D homogeneous).
    pub to_uv: Mat3,
}

impl Default for BitmapOptions {
    fn default() -> Self {
        BitmapOptions {
            raw: false,
            filter: TexFilter::Bilinear,
            wrap: WrapMode::Repeat,
            to_uv: Mat3::IDENTITY,
        }
    }
}

/// A decoded image in linear RGB, row-major, top row first.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bitmap {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
    pub options: BitmapOptions,
}

/// A spatially varying RGB quantity, evaluated at a surface's uv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Texture {
    Constant(Rgb),
    Bitmap(Bitmap),
    /// Mitsuba's `checkerboard`: `color0` where ⌊u·2⌋+⌊v·2⌋ is even (after `to_uv`).
    Checkerboard {
        color0: Rgb,
        color1: Rgb,
        to_uv: Mat3,
    },
}

impl Texture {
    /// Loads a PNG, JPEG or EXR file as Mitsuba's `bitmap` does.
    pub fn load_bitmap(path: &Path, options: BitmapOptions) -> crate::Result<Texture> {
        let _ = (path, options);
        Err(crate::Error::Invalid(
            "bitmap textures: not yet built".into(),
        ))
    }
    #[inline]
    pub fn eval(&self, _uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            _ => Rgb::ZERO,
        }
    }
    /// Largest channel over the whole texture (albedo bounds, light power).
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_element(),
            _ => 0.0,
        }
    }
}
