//! Parameters of the integrators other than `path`: Mitsuba 3's `direct`
//! (`src/integrators/direct.cpp`).

use super::Builder;
use crate::scene::props::Props;
use crate::scene::{IntegratorDesc, IntegratorKind};

impl Builder<'_> {
    /// `direct`: `shading_samples` (default 1) sets both counts; `emitter_samples` and
    /// `bsdf_samples` (default `shading_samples`) set them one by one, but not together
    /// with `shading_samples`; at least one sample in all; `hide_emitters` false.
    pub(super) fn direct_integrator(&mut self, p: &Props) -> crate::Result<IntegratorDesc> {
        if p.has("shading_samples") && (p.has("emitter_samples") || p.has("bsdf_samples")) {
            return Err(p.err(
                "cannot specify both 'shading_samples' and ('emitter_samples' and/or 'bsdf_samples')",
            ));
        }
        let count = |name: &'static str, default: i64| -> crate::Result<u32> {
            let v = p.int_or(name, default)?;
            if !(0..=1 << 16).contains(&v) {
                return Err(p.err(format!(
                    "\"{name}\" must be a sample count between 0 and 65536, not {v}"
                )));
            }
            Ok(v as u32)
        };
        let shading = count("shading_samples", 1)? as i64;
        let emitter_samples = count("emitter_samples", shading)?;
        let bsdf_samples = count("bsdf_samples", shading)?;
        if emitter_samples + bsdf_samples == 0 {
            return Err(p.err("must have at least 1 BSDF or emitter sample"));
        }
        let d = IntegratorDesc::default();
        let hide_emitters = p.bool_or("hide_emitters", d.hide_emitters)?;
        Ok(IntegratorDesc {
            kind: IntegratorKind::Direct {
                emitter_samples,
                bsdf_samples,
            },
            hide_emitters,
            ..d
        })
    }
}
