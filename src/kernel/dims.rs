//! The kernel's fixed dimension order — the contract with every sampler.
//!
//! | dims | use |
//! |---|---|
//! | 0, 1 | film position within the pixel |
//! | 2, 3 | lens (reserved for thin-lens cameras; pinhole ignores them) |
//! | 4 + 7b + 0 | bounce b: light selection |
//! | 4 + 7b + 1, 2 | bounce b: position on the light |
//! | 4 + 7b + 3 | bounce b: BSDF lobe choice |
//! | 4 + 7b + 4, 5 | bounce b: BSDF direction |
//! | 4 + 7b + 6 | bounce b: Russian roulette |
//!
//! Bounce b is the vertex at path depth b (b = 0 is the first surface the camera sees).
//! Every bounce consumes its 7 dimensions at fixed offsets whether or not it uses them, so
//! a dimension always means the same thing — which is what property-A experiments need.

pub const FILM: u32 = 0;
pub const LENS: u32 = 2;
pub const FIRST_BOUNCE: u32 = 4;
pub const PER_BOUNCE: u32 = 7;
pub const LIGHT_SELECT: u32 = 0;
pub const LIGHT_2D: u32 = 1;
pub const BSDF_LOBE: u32 = 3;
pub const BSDF_2D: u32 = 4;
pub const ROULETTE: u32 = 6;

/// First dimension of bounce `depth`.
#[inline]
pub fn bounce_base(depth: u32) -> u32 {
    FIRST_BOUNCE + PER_BOUNCE * depth
}

/// Dimensions a path of Mitsuba `max_depth` can consume (`u32::MAX` when unbounded: the
/// sampler must then pad).
pub fn dimensions_needed(max_depth: i32) -> u32 {
    if max_depth < 0 {
        u32::MAX
    } else {
        // Vertices 0..max_depth-1 sample; the last vertex only reads emission.
        bounce_base(max_depth.max(0) as u32)
    }
}
