//! Integrator plugins, side by side as the kernel runs them (`kernel/path.rs`,
//! `kernel/direct.rs`, `kernel/aov.rs`): Mitsuba 3's `path` (`src/integrators/path.cpp`),
//! `direct` (`direct.cpp`) and `aov` (`aov.cpp`), each parsing its own parameters.

use super::{Builder, unsupported};
use crate::kernel::aov::AovDesc;
use crate::scene::props::{Class, Props};
use crate::scene::{IntegratorDesc, IntegratorKind};

/// The integrator plugins ptlab has, as the "unsupported" error lists them.
const SUPPORTED: &str = "path, direct, aov";

impl Builder<'_> {
    /// The `<integrator>` object `idx`, by its plugin name.
    pub(super) fn integrator(&mut self, idx: usize) -> crate::Result<IntegratorDesc> {
        let obj = &self.g.objs[idx];
        let p = Props::new(obj);
        let d = match obj.ty.as_str() {
            "path" => path_integrator(&p)?,
            "direct" => direct_integrator(&p)?,
            "aov" => self.aov_integrator(&p)?,
            _ => return Err(unsupported(&p, "integrator", SUPPORTED)),
        };
        p.finish(self.g)?;
        Ok(d)
    }

    /// `aov`: `aovs` (required, Mitsuba's `props.string("aovs")`) and exactly one nested
    /// integrator, `path` or `direct`, whose name prefixes its channels. The result is the
    /// nested integrator's description with [`IntegratorDesc::aov`] set.
    fn aov_integrator(&mut self, p: &Props) -> crate::Result<IntegratorDesc> {
        let Some((list, list_prop)) = p.string("aovs")? else {
            return Err(p.err("the parameter \"aovs\" is required (a list of <name>:<type> pairs)"));
        };
        let children = p.objects();
        let [child] = children.as_slice() else {
            return Err(p.err(format!(
                "ptlab's aov renders exactly one nested integrator (path or direct), but {} \
                 were given",
                children.len()
            )));
        };
        let idx = self.child_of_class(p, child, Class::Integrator)?;
        if self.g.objs[idx].ty == "aov" {
            return Err(p.err_at(child, "an aov integrator cannot nest another aov"));
        }
        p.consume(child);
        let mut inner = self.integrator(idx)?;
        let aov = AovDesc::parse(&child.name, list).map_err(|e| p.err_at(list_prop, e))?;
        inner.aov = Some(aov);
        Ok(inner)
    }
}

/// `path`: `max_depth` −1 (or ≥ 0), `rr_depth` 5 (> 0), `hide_emitters` false.
fn path_integrator(p: &Props) -> crate::Result<IntegratorDesc> {
    let d = IntegratorDesc::default();
    let max_depth = p.int_or("max_depth", d.max_depth as i64)?;
    let rr_depth = p.int_or("rr_depth", d.rr_depth as i64)?;
    let hide_emitters = p.bool_or("hide_emitters", d.hide_emitters)?;
    if max_depth < -1 || max_depth > i32::MAX as i64 {
        return Err(p.err("\"max_depth\" must be set to -1 (infinite) or a value >= 0"));
    }
    if rr_depth <= 0 || rr_depth > i32::MAX as i64 {
        return Err(p.err("\"rr_depth\" must be set to a value greater than zero"));
    }
    Ok(IntegratorDesc {
        kind: IntegratorKind::Path,
        max_depth: max_depth as i32,
        rr_depth: rr_depth as i32,
        hide_emitters,
        ..d
    })
}

/// `direct`: `shading_samples` (default 1) sets both counts; `emitter_samples` and
/// `bsdf_samples` (default `shading_samples`) set them one by one, but not together with
/// `shading_samples`; at least one sample in all; `hide_emitters` false.
fn direct_integrator(p: &Props) -> crate::Result<IntegratorDesc> {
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

#[cfg(test)]
mod tests {
    /// `docs/mitsuba.md`'s integrator row lists exactly the integrators the loader takes
    /// (the other kinds' rows are held to their registries in `plugins::registry`).
    #[test]
    fn docs_integrator_row_matches_the_supported_list() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/mitsuba.md");
        let doc = std::fs::read_to_string(path).expect("docs/mitsuba.md");
        let row = doc
            .lines()
            .find(|l| l.starts_with("| integrator | "))
            .expect("an integrator row in docs/mitsuba.md");
        let listed: Vec<&str> = row.split('`').skip(1).step_by(2).collect();
        let supported: Vec<&str> = super::SUPPORTED.split(", ").collect();
        assert_eq!(listed, supported);
    }
}
