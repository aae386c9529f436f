//! Mitsuba 3's `checkerboard` (`src/textures/checkerboard.cpp`): after `to_uv`, `color0`
//! where the fractional parts of u and v are both `> 0.5` or both `≤ 0.5`, `color1`
//! elsewhere (Mitsuba's `eval`; note the boundary: a fractional part of exactly 0.5 counts
//! as the lower half).

use crate::math::{Mat3, Rgb, Vec2};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

#[inline]
pub fn eval(color0: Rgb, color1: Rgb, to_uv: &Mat3, uv: Vec2) -> Rgb {
    let uv = to_uv.transform_point2(uv);
    let f = uv - uv.floor();
    if (f.x > 0.5) == (f.y > 0.5) {
        color0
    } else {
        color1
    }
}

/// Mitsuba's `Checkerboard::eval_1` (the scalar lookup that e.g. `mask`'s `opacity` uses):
/// its test is `neq` where `eval`'s is `eq`, so the colours are **swapped** relative to
/// [`eval`] — `color0` where exactly one fractional part is `> 0.5`. Reproduced on purpose
/// (checked against Mitsuba 3.9.1: color0 = 1, color1 = 0 gives `eval` 1 but `eval_1` 0 at
/// uv (0.25, 0.25)).
#[inline]
pub fn eval_1_colors(color0: Rgb, color1: Rgb, to_uv: &Mat3, uv: Vec2) -> Rgb {
    eval(color1, color0, to_uv, uv)
}

// ---------------------------------------------------------------- parameters

/// `checkerboard.cpp`'s parameters: `color0` 0.4, `color1` 0.2 (constant colours here),
/// `to_uv`.
pub(crate) fn from_props(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<super::Texture> {
    Ok(super::Texture::Checkerboard {
        color0: b.color_param(p, "color0", 0.4)?,
        color1: b.color_param(p, "color1", 0.2)?,
        to_uv: super::to_uv_param(p)?,
    })
}
