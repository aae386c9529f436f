//! Textures (Mitsuba's `rgb` constants, `bitmap`, `checkerboard`).
//!
//! `bitmap` and `checkerboard` live in their own modules; this one keeps the enum and
//! dispatches with `match` (no trait objects, no allocation: `eval` is in the hot loop).

pub mod bitmap;
pub mod checkerboard;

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
    /// `raw`: skip sRGB → linear decoding of 8- and 16-bit images.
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
    /// Mitsuba's `checkerboard`: `color0` where frac(u) > ½ and frac(v) > ½ agree (after `to_uv`).
    Checkerboard {
        color0: Rgb,
        color1: Rgb,
        to_uv: Mat3,
    },
}

impl Texture {
    /// Loads a PNG or EXR file as Mitsuba's `bitmap` does (JPEG: an explicit error, no
    /// decoder is available to the project).
    pub fn load_bitmap(path: &Path, options: BitmapOptions) -> crate::Result<Texture> {
        bitmap::load(path, options).map(Texture::Bitmap)
    }
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Bitmap(b) => bitmap::eval(b, uv),
            Texture::Checkerboard {
                color0,
                color1,
                to_uv,
            } => checkerboard::eval(*color0, *color1, to_uv, uv),
        }
    }
    /// Largest channel over the whole texture (albedo bounds, light power).
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_element(),
            Texture::Bitmap(b) => bitmap::max_value(b),
            Texture::Checkerboard { color0, color1, .. } => {
                color0.max_element().max(color1.max_element())
            }
        }
    }
}
