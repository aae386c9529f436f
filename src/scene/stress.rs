//! Generated Mitsuba 3 scenes of any size, for measuring how the loader scales
//! (`benches/loader.rs`, the `loader-scale` experiment) and for tests that a load stays
//! linear in the file size.
//!
//! Each layout is a valid scene that both ptlab and Mitsuba 3 load: one camera, one light
//! and `n` analytic spheres on a jittered grid in the unit cube, each with its own nested
//! `diffuse` BSDF — the shape of an exported scene with tens of thousands of objects (a
//! forest, a city, a LEGO set). [`Layout::Defaults`] additionally declares one `<default>`
//! per sphere and uses it as that sphere's radius, which exercises `$name` substitution with
//! a long parameter list.

use std::fmt::Write as _;

/// How a generated scene is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// One element per line, indented (how exporters write).
    Pretty,
    /// The whole document on one line (minified exports; every element's line is 1).
    OneLine,
    /// `n` `<default name="rI" value="…"/>` declarations, then `n` spheres whose radius is
    /// `$rI`.
    Defaults,
}

impl Layout {
    pub const ALL: [Layout; 3] = [Layout::Pretty, Layout::OneLine, Layout::Defaults];

    /// A short name for file names and bench ids.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Pretty => "spheres-pretty",
            Layout::OneLine => "spheres-one-line",
            Layout::Defaults => "defaults",
        }
    }

    pub fn from_name(s: &str) -> Option<Layout> {
        Layout::ALL.into_iter().find(|l| l.name() == s)
    }
}

/// The document for `n` spheres in `layout` (deterministic: the same text for the same
/// arguments).
pub fn spheres_xml(n: usize, layout: Layout) -> String {
    let (nl, ind) = match layout {
        Layout::OneLine => ("", ""),
        _ => ("\n", "    "),
    };
    let mut s = String::with_capacity(200 + n * 200);
    let _ = write!(
        s,
        "<scene version=\"3.0.0\">{nl}\
         {ind}<sensor type=\"perspective\">{nl}\
         {ind}{ind}<float name=\"fov\" value=\"45\"/>{nl}\
         {ind}{ind}<transform name=\"to_world\"><lookat origin=\"0.5, 0.5, 3\" target=\"0.5, 0.5, 0.5\" up=\"0, 1, 0\"/></transform>{nl}\
         {ind}{ind}<film type=\"hdrfilm\"><integer name=\"width\" value=\"32\"/><integer name=\"height\" value=\"32\"/></film>{nl}\
         {ind}</sensor>{nl}\
         {ind}<emitter type=\"constant\"><rgb name=\"radiance\" value=\"1\"/></emitter>{nl}"
    );
    // Grid cell size so that n cells fill the unit cube.
    let side = (n as f64).cbrt().ceil().max(1.0) as usize;
    let cell = 1.0 / side as f64;
    if layout == Layout::Defaults {
        for i in 0..n {
            let _ = write!(
                s,
                "{ind}<default name=\"r{i}\" value=\"{:.6}\"/>{nl}",
                radius(i, cell)
            );
        }
    }
    for i in 0..n {
        let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
        let j = jitter(i as u64);
        let c = [
            (x as f64 + 0.5 + 0.2 * j[0]) * cell,
            (y as f64 + 0.5 + 0.2 * j[1]) * cell,
            (z as f64 + 0.5 + 0.2 * j[2]) * cell,
        ];
        let r = if layout == Layout::Defaults {
            format!("$r{i}")
        } else {
            format!("{:.6}", radius(i, cell))
        };
        let _ = write!(
            s,
            "{ind}<shape type=\"sphere\">{nl}\
             {ind}{ind}<point name=\"center\" x=\"{:.6}\" y=\"{:.6}\" z=\"{:.6}\"/>{nl}\
             {ind}{ind}<float name=\"radius\" value=\"{r}\"/>{nl}\
             {ind}{ind}<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"{:.3}, {:.3}, {:.3}\"/></bsdf>{nl}\
             {ind}</shape>{nl}",
            c[0],
            c[1],
            c[2],
            0.2 + 0.6 * (0.5 + 0.5 * j[0]),
            0.2 + 0.6 * (0.5 + 0.5 * j[1]),
            0.2 + 0.6 * (0.5 + 0.5 * j[2]),
        );
    }
    s.push_str("</scene>\n");
    s
}

fn radius(i: usize, cell: f64) -> f64 {
    cell * (0.2 + 0.1 * (0.5 + 0.5 * jitter(i as u64 ^ 0x9e37)[0]))
}

/// Three values in [-1, 1) from an integer (SplitMix64), so the layout needs no RNG state.
fn jitter(i: u64) -> [f64; 3] {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut out = [0.0; 3];
    for o in &mut out {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^= x >> 31;
        *o = (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every layout loads and yields exactly `n` spheres, and the one-line layout is one
    /// line: the generator produces what the measurements claim to measure.
    #[test]
    fn layouts_load_with_n_spheres() {
        for layout in Layout::ALL {
            let xml = spheres_xml(50, layout);
            let desc = crate::scene::load_str(&xml, std::path::Path::new("."), &[])
                .unwrap_or_else(|e| panic!("{layout:?}: {e}"));
            assert_eq!(desc.spheres.len(), 50, "{layout:?}");
            assert_eq!(desc.bsdfs.len(), 50, "{layout:?}");
            assert_eq!(
                layout == Layout::OneLine,
                xml.trim_end().lines().count() == 1
            );
            assert_eq!(Layout::from_name(layout.name()), Some(layout));
        }
        assert_eq!(
            spheres_xml(7, Layout::Pretty),
            spheres_xml(7, Layout::Pretty)
        );
    }
}
