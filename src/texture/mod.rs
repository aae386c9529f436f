//! Textures (Mitsuba's `rgb` constants, `bitmap`, `checkerboard`, `mesh_attribute`).
//!
//! `bitmap` and `checkerboard` live in their own modules; this one keeps the enum and
//! dispatches with `match` (no trait objects, no allocation: `eval` is in the hot loop).
//! Each plugin's module reads its Mitsuba parameters (`from_props`, registered in
//! [`PLUGINS`]; `mesh_attribute`'s module holds only that).

pub mod bitmap;
pub mod checkerboard;
pub mod image_formats;
pub mod mesh_attribute;

use crate::math::{Mat3, Rgb, Vec2};
use crate::scene::plugins::registry::{Ctor, Registry};
use crate::scene::props::Props;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Mitsuba's texture plugins by name, each constructor beside its implementation (the
/// order of the unsupported-plugin error's list).
pub(crate) static PLUGINS: Registry<Ctor<Texture>> = Registry {
    kind: "texture",
    plugins: &[
        ("bitmap", bitmap::from_props),
        ("checkerboard", checkerboard::from_props),
        ("mesh_attribute", mesh_attribute::from_props),
    ],
    first: &[],
    also: &[],
};

/// `to_uv` of `bitmap` and `checkerboard` (Mitsuba's `Texture` base reads it): the uv
/// transform, identity by default.
pub(crate) fn to_uv_param(p: &Props<'_>) -> crate::Result<Mat3> {
    Ok(crate::scene::transform::to_uv(
        &p.transform("to_uv")?.unwrap_or(glam::DMat4::IDENTITY),
    ))
}

/// How many distinct mesh attributes (`vertex_*`/`face_*` names) the `mesh_attribute`
/// textures of one scene may read: the hit carries one interpolated value per slot, so
/// the bound keeps [`AttributeValues`] small and fixed-size (no allocation per hit).
pub const MAX_ATTRIBUTE_SLOTS: usize = 4;

/// The mesh-attribute values at a surface point, one per slot (the scene's
/// [`crate::scene::SceneDesc::attribute_names`]); zero where the hit shape lacks the
/// attribute or is not a mesh. A 1-channel attribute is stored in all three channels.
pub type AttributeValues = [Rgb; MAX_ATTRIBUTE_SLOTS];

/// No attributes (every slot zero).
pub const NO_ATTRIBUTES: AttributeValues = [Rgb::ZERO; MAX_ATTRIBUTE_SLOTS];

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
    /// Mitsuba's `mesh_attribute` (`src/textures/mesh_attribute.cpp`): the hit mesh's
    /// attribute `name` (`vertex_*` interpolated with the barycentrics, `face_*` constant
    /// per face), times `scale`; `slot` is its index in the hit's [`AttributeValues`].
    MeshAttribute {
        name: String,
        slot: u32,
        scale: f32,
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
        self.eval_at(uv, &NO_ATTRIBUTES)
    }
    /// [`Texture::eval`] at a surface point that also carries mesh-attribute values.
    ///
    /// A constant (every `<rgb>` reflectance, the common case) is answered inline at the
    /// call site; the other variants go through one out-of-line `match`, as
    /// [`crate::bsdf::Bsdf::sample`] does for BSDFs (issue #15: the call, prologue and
    /// dispatch of the whole match were ≈ 30 instructions per lookup of a constant, twice
    /// per diffuse bounce).
    #[inline(always)]
    pub fn eval_at(&self, uv: Vec2, attrs: &AttributeValues) -> Rgb {
        if let Texture::Constant(c) = self {
            return *c;
        }
        self.eval_at_any(uv, attrs)
    }
    /// [`Texture::eval_at`] of any texture, by one `match`.
    #[inline(never)]
    fn eval_at_any(&self, uv: Vec2, attrs: &AttributeValues) -> Rgb {
        match self {
            Texture::MeshAttribute { slot, scale, .. } => attrs[*slot as usize] * *scale,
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
        self.eval_1_at(uv, &NO_ATTRIBUTES)
    }
    /// [`Texture::eval_1`] at a surface point with mesh-attribute values: a 1-channel
    /// attribute gives its value (Mitsuba's `eval_attribute_1`), a colour its luminance
    /// (where Mitsuba's `eval_attribute_1` refuses a 3-channel attribute).
    ///
    /// Constants inline, the rest out of line, as [`Texture::eval_at`].
    #[inline(always)]
    pub fn eval_1_at(&self, uv: Vec2, attrs: &AttributeValues) -> f32 {
        if let Texture::Constant(c) = self {
            return if c.x == c.y && c.y == c.z {
                c.x
            } else {
                channel_mean(*c)
            };
        }
        self.eval_1_at_any(uv, attrs)
    }
    /// [`Texture::eval_1_at`] of any texture, by one `match`.
    #[inline(never)]
    fn eval_1_at_any(&self, uv: Vec2, attrs: &AttributeValues) -> f32 {
        match self {
            Texture::MeshAttribute { slot, scale, .. } => {
                let c = attrs[*slot as usize];
                let v = if c.x == c.y && c.y == c.z {
                    c.x
                } else {
                    crate::math::luminance(c)
                };
                v * *scale
            }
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
            Texture::Constant(_) | Texture::Checkerboard { .. } | Texture::MeshAttribute { .. } => {
                Vec2::ZERO
            }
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
            // Mitsuba's `Texture::mean` default (no mean over a mesh's attribute data).
            Texture::MeshAttribute { scale, .. } => *scale,
        }
    }
    /// Mitsuba's `Texture::is_spatially_varying`: false only for constants (`spot` refuses
    /// a constant `texture`).
    pub fn is_spatially_varying(&self) -> bool {
        !matches!(self, Texture::Constant(_))
    }
    /// Mitsuba's `Texture::resolution`: a bitmap's size in texels, `(1, 1)` for every other
    /// texture (what `projector` takes its aspect ratio from).
    pub fn resolution(&self) -> (u32, u32) {
        match self {
            Texture::Bitmap(b) => (b.width, b.height),
            _ => (1, 1),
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
            // Attribute data is not bounded by the texture; callers use this for albedo
            // bounds, where the attribute's colour range [0, 1] applies.
            Texture::MeshAttribute { scale, .. } => scale.abs(),
        }
    }
}
