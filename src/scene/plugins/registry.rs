//! A registry per plugin kind: Mitsuba plugin name → constructor, in the order ptlab's
//! "supported: …" lists give them. Mitsuba registers each plugin from its own file
//! (`MI_EXPORT_PLUGIN` in `src/bsdfs/diffuse.cpp` …) and its `PluginManager` looks the
//! name up; here each kind's table sits beside the kind (`bsdf::PLUGINS`, …) and each
//! constructor beside its plugin's implementation, so that adding a plugin is one file plus
//! one line of its kind's table. The graph walk (`plugins.rs`) calls [`Registry::build`],
//! which is also the one source of the unsupported-plugin error's list.

use super::{Builder, unsupported};
use crate::scene::props::Props;

/// A plugin's constructor: reads its parameters (Mitsuba's names, defaults and messages)
/// from `p`, building nested objects through the [`Builder`]. The caller checks that every
/// parameter was used (`Props::finish`) afterwards.
pub(crate) type Ctor<T> = fn(&mut Builder<'_>, &Props<'_>) -> crate::Result<T>;

/// One kind's plugins; `F` is the kind's constructor type ([`Ctor`], or one with more
/// arguments where the graph walk passes what it built first, as for sensors).
pub(crate) struct Registry<F: 'static> {
    /// The kind as the unsupported-plugin error names it (`bsdf`, `texture`, …).
    pub kind: &'static str,
    /// (Mitsuba plugin name, constructor), in the order of the "supported" list.
    pub plugins: &'static [(&'static str, F)],
    /// Names the graph walk handles itself, listed after the table's (`shapegroup`).
    pub also: &'static [&'static str],
    /// Entries listed before the table's (the `area` emitter, built through its shape).
    pub first: &'static [&'static str],
}

impl<F> Registry<F> {
    /// The constructor registered as `name`.
    pub(crate) fn get(&self, name: &str) -> Option<&F> {
        self.plugins
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, f)| f)
    }

    /// Every plugin name of the kind (the table's and [`Registry::also`]; not the
    /// descriptions in [`Registry::first`]).
    pub(crate) fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.plugins
            .iter()
            .map(|&(n, _)| n)
            .chain(self.also.iter().copied())
    }

    /// The "supported" list of the unsupported-plugin error: `a, b, c`.
    pub(crate) fn supported(&self) -> String {
        self.first
            .iter()
            .copied()
            .chain(self.names())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The constructor of `p`'s plugin, or the unsupported-plugin error listing the kind's
    /// plugins.
    pub(crate) fn find(&self, p: &Props<'_>) -> crate::Result<&F> {
        self.get(&p.obj.ty)
            .ok_or_else(|| unsupported(p, self.kind, &self.supported()))
    }
}

impl<T> Registry<Ctor<T>> {
    /// Builds the object `p` describes with the constructor of its plugin, or the
    /// unsupported-plugin error listing the kind's plugins.
    pub(crate) fn build(&self, b: &mut Builder<'_>, p: &Props<'_>) -> crate::Result<T> {
        let ctor = *self.find(p)?;
        ctor(b, p)
    }
}

#[cfg(test)]
mod tests {
    /// Every kind's registry: its kind name and its plugin names (for emitters, with
    /// `area`, which the shapes build).
    fn registries() -> Vec<(&'static str, Vec<&'static str>, String)> {
        let mut emitters = vec!["area"];
        emitters.extend(crate::emitter::PLUGINS.names());
        vec![
            (
                "shape",
                crate::scene::shapes::PLUGINS.names().collect(),
                crate::scene::shapes::PLUGINS.supported(),
            ),
            (
                "bsdf",
                crate::bsdf::PLUGINS.names().collect(),
                crate::bsdf::PLUGINS.supported(),
            ),
            (
                "texture",
                crate::texture::PLUGINS.names().collect(),
                crate::texture::PLUGINS.supported(),
            ),
            ("emitter", emitters, crate::emitter::PLUGINS.supported()),
            (
                "sensor",
                crate::scene::camera::SENSORS.names().collect(),
                crate::scene::camera::SENSORS.supported(),
            ),
            (
                "film",
                crate::film::PLUGINS.names().collect(),
                crate::film::PLUGINS.supported(),
            ),
            (
                "rfilter",
                crate::film::filter::PLUGINS.names().collect(),
                crate::film::filter::PLUGINS.supported(),
            ),
            (
                "sampler",
                crate::sampler::PLUGINS.names().collect(),
                crate::sampler::PLUGINS.supported(),
            ),
        ]
    }

    /// The "supported" lists of the unsupported-plugin errors are exactly the texts the
    /// loader printed before the registries existed (tests and users match on them).
    #[test]
    fn supported_lists_are_unchanged() {
        let want = [
            (
                "shape",
                "obj, ply, serialized, rectangle, cube, disk, sphere, cylinder, shapegroup, instance",
            ),
            (
                "bsdf",
                "diffuse, conductor, roughconductor, dielectric, thindielectric, roughdielectric, twosided, plastic, roughplastic, mask, bumpmap, normalmap, blendbsdf, pplastic",
            ),
            ("texture", "bitmap, checkerboard, mesh_attribute"),
            (
                "emitter",
                "area (inside a shape), point, spot, projector, directional, constant, envmap",
            ),
            ("sensor", "perspective, thinlens, orthographic"),
            ("film", "hdrfilm"),
            ("rfilter", "box, tent, gaussian"),
            (
                "sampler",
                "independent, stratified, multijitter, orthogonal, ldsampler",
            ),
        ];
        let got = registries();
        assert_eq!(got.len(), want.len());
        for ((kind, _, supported), (want_kind, want_list)) in got.iter().zip(want) {
            assert_eq!(*kind, want_kind);
            assert_eq!(supported, want_list, "the {kind} registry's supported list");
        }
    }

    /// `docs/mitsuba.md`'s table of supported plugins lists exactly each registry's names,
    /// in order (the integrator row is held to `plugins::integrators`'s list by its own test).
    #[test]
    fn docs_plugin_table_matches_the_registries() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/mitsuba.md");
        let doc = std::fs::read_to_string(path).expect("docs/mitsuba.md");
        for (kind, names, _) in registries() {
            let prefix = format!("| {kind} | ");
            let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with(&prefix)).collect();
            assert_eq!(rows.len(), 1, "one table row for {kind} in docs/mitsuba.md");
            let listed: Vec<&str> = rows[0][prefix.len()..]
                .split('`')
                .skip(1)
                .step_by(2)
                .collect();
            assert_eq!(
                listed, names,
                "docs/mitsuba.md's {kind} row against the {kind} registry"
            );
        }
    }

    /// Names are unique within a kind, so a lookup cannot shadow a plugin.
    #[test]
    fn names_are_unique_per_kind() {
        for (kind, names, _) in registries() {
            let mut sorted = names.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), names.len(), "duplicate {kind} plugin name");
        }
    }
}
