//! Textures (Mitsuba's `rgb` constants, `bitmap`, `checkerboard`).
//!
//! `bitmap` and `checkerboard` live in their own modules; this one keeps the enum and
//! dispatches with `match` (no trait objects, no allocation: `eval` is in the hot loop).

pub mod bitmap;
pub mod checkerboard;
pub mod image_formats;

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

/// `dr::mean` of an RGB triple.
#[inline]
fn channel_mean(c: Rgb) -> f32 {
    (c.x + c.y + c.z) / 3.0
}

impl Texture {
    /// Loads a PNG, JPEG or EXR file as Mitsuba's `bitmap` does.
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
    /// Mitsuba's `Texture::eval_1` in RGB variants, for scalar parameters such as `mask`'s
    /// `opacity`: a constant colour gives the mean of its channels (`srgb.cpp`), a bitmap the
    /// luminance of its filtered RGB (`bitmap.cpp`), a checkerboard its colours' `eval_1`
    /// with the two colours swapped (see [`checkerboard::eval_1_colors`]). (Checked against
    /// Mitsuba 3.9.1: `rgb` (0.7, 0.12, 0.08) → 0.3, a red texel → 0.212671.)
    ///
    /// A constant with three equal channels returns that value exactly, as Mitsuba's
    /// `uniform` texture (what a `<float>` parameter becomes) does: `alpha` = 0.1 must be
    /// 0.1, not the rounded mean of three copies.
    #[inline]
    pub fn eval_1(&self, uv: Vec2) -> f32 {
        match self {
            Texture::Constant(c) if c.x == c.y && c.y == c.z => c.x,
            Texture::Constant(c) => channel_mean(*c),
            Texture::Bitmap(b) => crate::math::luminance(bitmap::eval(b, uv)),
            Texture::Checkerboard {
                color0,
                color1,
                to_uv,
            } => channel_mean(checkerboard::eval_1_colors(*color0, *color1, to_uv, uv)),
        }
    }
    /// Mitsuba's `Texture::eval_1_grad`: the uv gradient of [`Texture::eval_1`], which
    /// `bumpmap` perturbs normals with. A bilinear bitmap differentiates its bilinear
    /// interpolation of texel luminances (`bitmap.cpp`); constants, nearest-neighbour
    /// bitmaps and checkerboards are piecewise constant, so their gradient is zero.
    #[inline]
    pub fn eval_1_grad(&self, uv: Vec2) -> Vec2 {
        match self {
            Texture::Bitmap(b) => bitmap::eval_1_grad(b, uv),
            Texture::Constant(_) | Texture::Checkerboard { .. } => Vec2::ZERO,
        }
    }
    /// Mitsuba's `Texture::mean()` in RGB variants (what `plastic`/`roughplastic` weigh their
    /// lobes with): the channel mean of a constant, the mean texel luminance of a bitmap
    /// (`bitmap.cpp` `rebuild_internals`), half the sum of a checkerboard's colour means.
    pub fn mean(&self) -> f32 {
        match self {
            Texture::Constant(c) => channel_mean(*c),
            Texture::Bitmap(b) => {
                let sum: f64 = b
                    .pixels
                    .iter()
                    .map(|&p| crate::math::luminance(p) as f64)
                    .sum();
                (sum / b.pixels.len() as f64) as f32
            }
            Texture::Checkerboard { color0, color1, .. } => {
                0.5 * (channel_mean(*color0) + channel_mean(*color1))
            }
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
