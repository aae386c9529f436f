//! Textures (Mitsuba's `srgb`/`rgb` constants, `bitmap`, `checkerboard`).
//!
//! INTERFACE — implemented by the BSDF/emitter work; the kernel and loader rely only on
//! what is declared here.

use crate::math::{Rgb, Vec2};
use serde::{Deserialize, Serialize};

/// A spatially varying RGB quantity, evaluated at a surface's uv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Texture {
    Constant(Rgb),
}

impl Texture {
    #[inline]
    pub fn eval(&self, _uv: Vec2) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
        }
    }
    /// Largest channel over the whole texture (used for albedo bounds and light power).
    pub fn max_value(&self) -> f32 {
        match self {
            Texture::Constant(c) => c.max_element(),
        }
    }
}
