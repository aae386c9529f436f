//! A nested BSDF evaluated in a perturbed shading frame: the common part of Mitsuba 3's
//! `bumpmap` and `normalmap` adapters (`src/bsdfs/bumpmap.cpp`, `normalmap.cpp`).
//!
//! Both build a frame `P` in the local coordinates of the current shading frame, hand the
//! nested BSDF `wi`, `wo` expressed in `P`, and keep only the directions for which the
//! perturbed and the unperturbed cosines of `wo` have the same sign (Mitsuba's
//! `cos_theta(wo) · cos_theta(perturbed_wo) > 0`), so that a perturbed normal never lets
//! light leak through the true surface. The rotation has a unit Jacobian, so densities
//! carry over unchanged.
//!
//! Values (`eval` and the sample weight, not the density) are multiplied by the bump
//! shadowing term of Conty Estevez, Lecocq and Stein 2019 ("A Microfacet-Based Shadowing
//! Function to Solve the Bump Terminator Problem", *Ray Tracing Gems*, ch. 12), which
//! Mitsuba 3.9.1 applies in both adapters: a Smith GGX `G1(wo)` about the unperturbed
//! normal with `α² = min(1, tan²δ / 8)`, δ the angle between the perturbed and the
//! unperturbed normal. (Measured against Mitsuba 3.9.1: a normal-mapped diffuse BSDF's
//! sample weight is this term, not 1; `tests/bsdf_adapters.rs` holds the point values.)

use super::{Bsdf, BsdfSample, ShadingPoint};
use crate::math::{Frame, Rgb, Vec3};
use crate::scene::plugins::Builder;
use crate::scene::props::Props;

/// The perturbed frame at one shading point.
#[derive(Clone, Copy, Debug)]
pub struct Perturbed {
    /// `P` in the local coordinates of the caller's shading frame.
    pub local: Frame,
    /// `α²` of the shadowing term (from the tilt of `P.n`).
    alpha2: f32,
    /// What the nested BSDF sees: the same surface with `P` as its frame (in world space).
    pub nested_sp: ShadingPoint,
}

impl Perturbed {
    /// `local` must be orthonormal; the nested shading point gets it composed with the
    /// caller's world frame (`dp_du`, `dp_dv` and the geometric normal stay, as in
    /// Mitsuba, where only `sh_frame` changes).
    #[inline]
    pub fn new(local: Frame, sp: &ShadingPoint) -> Perturbed {
        let f = &sp.frame;
        let nested_sp = ShadingPoint {
            frame: Frame {
                s: f.to_world(local.s),
                t: f.to_world(local.t),
                n: f.to_world(local.n),
            },
            ..*sp
        };
        let cos_d = local.n.z.abs().min(1.0);
        let tan2_d = (1.0 - cos_d * cos_d) / (cos_d * cos_d);
        let alpha2 = (0.125 * tan2_d).clamp(0.0, 1.0);
        Perturbed {
            local,
            alpha2,
            nested_sp,
        }
    }

    /// Conty Estevez et al.'s shadowing of the bumps towards `wo` (local, unperturbed).
    #[inline]
    fn shadowing(&self, wo: Vec3) -> f32 {
        let cos_i = wo.z.abs().max(1e-6);
        let tan2_i = (1.0 - cos_i * cos_i) / (cos_i * cos_i);
        2.0 / (1.0 + (1.0 + self.alpha2 * tan2_i).sqrt())
    }

    /// A frame that is not a frame (a zero or NaN normal, from a degenerate gradient or
    /// texel): Mitsuba's arithmetic gives NaN there and the sample is lost; ptlab returns
    /// black and no sample for the same points.
    #[inline]
    fn valid(&self) -> bool {
        self.local.n.is_finite() && self.local.s.is_finite() && self.local.t.is_finite()
    }

    pub fn sample(
        &self,
        nested: &Bsdf,
        _sp: &ShadingPoint,
        wi: Vec3,
        u_lobe: f32,
        u: [f32; 2],
    ) -> Option<BsdfSample> {
        if !self.valid() {
            return None;
        }
        let mut bs = nested.sample(&self.nested_sp, self.local.to_local(wi), u_lobe, u)?;
        let wo = self.local.to_world(bs.wo);
        let same_side = bs.wo.z * wo.z > 0.0;
        if !same_side || bs.weight == Rgb::ZERO {
            return None;
        }
        bs.wo = wo;
        bs.weight *= self.shadowing(wo);
        Some(bs)
    }

    pub fn eval_pdf(&self, nested: &Bsdf, _sp: &ShadingPoint, wi: Vec3, wo: Vec3) -> (Rgb, f32) {
        if !self.valid() {
            return (Rgb::ZERO, 0.0);
        }
        let pwo = self.local.to_local(wo);
        let same_side = wo.z * pwo.z > 0.0;
        if !same_side {
            return (Rgb::ZERO, 0.0);
        }
        let (f, pdf) = nested.eval_pdf(&self.nested_sp, self.local.to_local(wi), pwo);
        (f * self.shadowing(wo), pdf)
    }
}

// ---------------------------------------------------------------- parameters

/// The one nested BSDF of `bumpmap` and `normalmap`: Mitsuba's "Only a single BSDF child
/// object can be specified" / "Exactly one BSDF child object must be specified".
pub(crate) fn nested_bsdf(b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<Bsdf> {
    b.one_nested_bsdf(
        p,
        "only a single BSDF child object can be specified",
        "exactly one BSDF child object must be specified",
    )
}
