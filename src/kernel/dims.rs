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

//!
//! The `direct` integrator ([`super::direct`]) has no bounces; after film and lens it
//! draws its E emitter samples (3 dimensions each: selection, light 2D) and then its B BSDF
//! samples (3 each: lobe, direction 2D), see [`direct_emitter_base`] and
//! [`direct_bsdf_base`].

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

/// Offsets within one `direct` emitter sample.
pub const DIRECT_SELECT: u32 = 0;
pub const DIRECT_LIGHT_2D: u32 = 1;
/// Offsets within one `direct` BSDF sample.
pub const DIRECT_LOBE: u32 = 0;
pub const DIRECT_BSDF_2D: u32 = 1;

/// First dimension of the `direct` integrator's emitter sample `i`.
#[inline]
pub fn direct_emitter_base(i: u32) -> u32 {
    FIRST_BOUNCE + 3 * i
}

/// First dimension of the `direct` integrator's BSDF sample `j` (after all
/// `emitter_samples` emitter samples).
#[inline]
pub fn direct_bsdf_base(emitter_samples: u32, j: u32) -> u32 {
    FIRST_BOUNCE + 3 * (emitter_samples + j)
}

/// Dimensions one camera sample of `integrator` can consume.
pub fn dimensions_for(integrator: &crate::scene::IntegratorDesc) -> u32 {
    match integrator.kind {
        crate::scene::IntegratorKind::Path => dimensions_needed(integrator.max_depth),
        crate::scene::IntegratorKind::Direct {
            emitter_samples,
            bsdf_samples,
        } => direct_bsdf_base(emitter_samples, bsdf_samples),
    }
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
