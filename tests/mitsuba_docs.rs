//! Loading of Mitsuba 3's documentation scene suite (mitsuba-renderer/mitsuba-data,
//! `docs/scenes/` and `common/`), read in place from `$PTLAB_EXTERNAL_SCENES/mitsuba-data`
//! when that folder exists (skips otherwise; the project never needs it at run time).
//!
//! `MANIFEST.tsv` there lists every scene with what Mitsuba 3.9.1 `scalar_rgb` does and
//! whether it is in scope for ptlab (polarization, curves, SDF grids and media are not).
//! Every in-scope scene must either load, or be in [`WAITING`] with the unsupported plugin
//! it waits for — and then fail with exactly that plugin named. A listed scene that starts
//! loading fails the test too, so the list stays true as plugins land.

mod common;

/// In-scope scenes that do not load yet, and the text their error must contain (the
/// plugin ptlab does not support yet). Empty since the `aov` integrator landed.
const WAITING: &[(&str, &str)] = &[];

#[test]
fn in_scope_documentation_scenes_load_or_wait_for_a_named_plugin() {
    let Some(root) = common::mitsuba_docs_suite() else {
        eprintln!(
            "PTLAB_EXTERNAL_SCENES/mitsuba-data not present: skipping the documentation suite"
        );
        return;
    };
    let in_scope = common::mitsuba_docs_in_scope(&root);
    for (w, _) in WAITING {
        assert!(
            in_scope.iter().any(|s| s == w),
            "{w} is listed but not an in-scope scene"
        );
    }
    let (mut loaded, mut problems) = (0, Vec::new());
    for scene in &in_scope {
        let path = root.join("docs/scenes").join(scene);
        let result = ptlab::scene::mitsuba::load(&path, &[]);
        let waiting = WAITING.iter().find(|(s, _)| s == scene);
        match (result, waiting) {
            (Ok(_), None) => loaded += 1,
            (Ok(_), Some(_)) => problems.push(format!("{scene} loads now: remove it from WAITING")),
            (Err(e), Some((_, needle))) if e.to_string().contains(needle) => {}
            (Err(e), Some((_, needle))) => problems.push(format!(
                "{scene}: expected an error naming {needle:?}, got: {e}"
            )),
            (Err(e), None) => problems.push(format!("{scene} does not load: {e}")),
        }
    }
    eprintln!(
        "documentation suite: {loaded} of {} in-scope scenes load, {} wait for plugins",
        in_scope.len(),
        WAITING.len()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert_eq!(loaded + WAITING.len(), in_scope.len());
}
