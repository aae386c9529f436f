//! Spectra in RGB mode, converted exactly as Mitsuba 3's RGB variants convert them.
//!
//! Mitsuba's parser keeps a `<spectrum>` as wavelength:value pairs (or one uniform value) and
//! converts it when a plugin reads it as a texture (`Properties::get_texture_impl`,
//! `src/core/properties.cpp`). Where it is read decides how ([`Place`]):
//!
//! * **reflectance** (every bounded texture): `spectrum_list_to_srgb(…, bounded = true,
//!   d65 = true)` — the spectrum times the D65 illuminant, so a flat 1 is white — clamped to
//!   [0, 1]. A uniform value stays a uniform (grey) texture.
//! * **unbounded** (`get_unbounded_texture`: conductor `eta`/`k`): the same integral, clamped
//!   only below at 0.
//! * **emitter** (`radiance`, `intensity`, `irradiance` of an emitter): the spectrum alone
//!   (no D65: an equal-energy spectrum is purple-ish in sRGB), clamped below at 0; a
//!   uniform value `v` becomes `v · xyz_to_srgb(1, 1, 1)`, "so that RGB variants of Mitsuba
//!   match the behavior of spectral variants".
//!
//! `spectrum_list_to_srgb` (`src/core/spectrum.cpp`) is a 1000-point Riemann sum over
//! 360–830 nm of the piecewise-linear spectrum (zero outside its first and last wavelength)
//! times the CIE 1931 colour-matching functions (linear interpolation of the 5 nm table,
//! `cie1931_xyz`) and optionally `cie_d65` (the 5 nm D65 table · 1/98.997…), scaled by
//! `(830 − 360)/1000 · MI_CIE_Y_NORMALIZATION` and mapped by Mitsuba's XYZ → linear sRGB
//! (Rec. 709, D65) matrix. The tables are data (`data/spectra/cie1931-d65-5nm.csv`, CIE
//! standard data in Mitsuba's single precision); `tests/spectra.rs` checks every place
//! against RGB values read back from Mitsuba 3.9.1 (`scripts/spectra-rgb.py`).

use glam::DVec3;
use std::path::Path;
use std::sync::OnceLock;

/// `MI_CIE_MIN`, `MI_CIE_MAX`, `MI_CIE_SAMPLES`.
pub const CIE_MIN: f64 = 360.0;
pub const CIE_MAX: f64 = 830.0;
pub const CIE_SAMPLES: usize = 95;
/// `MI_CIE_Y_NORMALIZATION`: a unit spectrum integrates to luminance 1 (Mitsuba's literals,
/// kept digit for digit).
#[allow(clippy::excessive_precision)]
const CIE_Y_NORMALIZATION: f64 = 1.0 / 106.750_259_399_414_062_5;
/// `MI_CIE_D65_NORMALIZATION`: D65 integrates to luminance 1.
#[allow(clippy::excessive_precision)]
const CIE_D65_NORMALIZATION: f64 = 1.0 / 98.997_417_518_762_55;
/// Mitsuba's `xyz_to_srgb` matrix (single-precision literals, rows, as written there).
#[allow(clippy::excessive_precision)]
const XYZ_TO_SRGB: [[f32; 3]; 3] = [
    [3.240479, -1.537150, -0.498535],
    [-0.969256, 1.875991, 0.041556],
    [0.055648, -0.204043, 1.057311],
];

/// Where a spectrum is read: decides D65 weighting and clamping (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    Reflectance,
    Unbounded,
    Emitter,
}

/// A `<spectrum>` value: one uniform value or wavelength:value pairs (strictly increasing
/// wavelengths, at least two, as Mitsuba's `Properties::Spectrum` requires).
#[derive(Clone, Debug, PartialEq)]
pub enum Spectrum {
    Uniform(f64),
    List {
        wavelengths: Vec<f64>,
        values: Vec<f64>,
    },
}

/// What a conversion gives: the RGB value, or a uniform scalar (Mitsuba's `uniform`
/// texture, for uniform spectra outside emitters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Converted {
    Rgb(DVec3),
    Uniform(f64),
}

struct Tables {
    xyz: [[f32; CIE_SAMPLES]; 3],
    d65: [f32; CIE_SAMPLES],
}

const TABLE_CSV: &str = include_str!("../../data/spectra/cie1931-d65-5nm.csv");

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = Tables {
            xyz: [[0.0; CIE_SAMPLES]; 3],
            d65: [0.0; CIE_SAMPLES],
        };
        let rows = TABLE_CSV
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("wavelength") && !l.is_empty());
        let mut n = 0;
        for (i, row) in rows.enumerate() {
            let f: Vec<f32> = row
                .split(',')
                .map(|x| x.parse().expect("CIE table: a number"))
                .collect();
            assert_eq!(
                f[0] as f64,
                CIE_MIN + 5.0 * i as f64,
                "CIE table: 5 nm steps"
            );
            for c in 0..3 {
                t.xyz[c][i] = f[1 + c];
            }
            t.d65[i] = f[4];
            n += 1;
        }
        assert_eq!(n, CIE_SAMPLES, "CIE table: 95 rows");
        t
    })
}

/// Mitsuba's table lookup (`cie1931_xyz`, `cie_d65`): linear interpolation at `w` nm.
fn lerp_table(tab: &[f32; CIE_SAMPLES], w: f64) -> f64 {
    if !(CIE_MIN..=CIE_MAX).contains(&w) {
        return 0.0;
    }
    let t = (w - CIE_MIN) * ((CIE_SAMPLES - 1) as f64 / (CIE_MAX - CIE_MIN));
    let i0 = (t as usize).min(CIE_SAMPLES - 2);
    let w1 = t - i0 as f64;
    (1.0 - w1) * tab[i0] as f64 + w1 * tab[i0 + 1] as f64
}

/// CIE 1931 XYZ colour-matching functions at `w` nm (zero outside 360–830).
pub fn cie1931_xyz(w: f64) -> DVec3 {
    let t = tables();
    DVec3::new(
        lerp_table(&t.xyz[0], w),
        lerp_table(&t.xyz[1], w),
        lerp_table(&t.xyz[2], w),
    )
}

/// CIE D65 at `w` nm, normalised to luminance 1 (`cie_d65`).
pub fn cie_d65(w: f64) -> f64 {
    lerp_table(&tables().d65, w) * CIE_D65_NORMALIZATION
}

/// Mitsuba's `xyz_to_srgb` (XYZ → linear Rec. 709 RGB).
pub fn xyz_to_srgb(xyz: DVec3) -> DVec3 {
    let m = |r: usize| {
        XYZ_TO_SRGB[r][0] as f64 * xyz.x
            + XYZ_TO_SRGB[r][1] as f64 * xyz.y
            + XYZ_TO_SRGB[r][2] as f64 * xyz.z
    };
    DVec3::new(m(0), m(1), m(2))
}

/// `spectrum_list_to_srgb(wavelengths, values, bounded, d65)`: the RGB value and whether it
/// was clamped (Mitsuba warns "clamping out-of-gamut color" then).
pub fn list_to_srgb(
    wavelengths: &[f64],
    values: &[f64],
    bounded: bool,
    d65: bool,
) -> (DVec3, bool) {
    const STEPS: usize = 1000;
    let (first, last) = (wavelengths[0], wavelengths[wavelengths.len() - 1]);
    let mut xyz = DVec3::ZERO;
    for i in 0..STEPS {
        let w = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        if w < first || w > last {
            continue;
        }
        // `math::find_interval`: the last index whose wavelength is ≤ w, within [0, n − 2].
        let idx = wavelengths
            .partition_point(|&x| x <= w)
            .saturating_sub(1)
            .min(wavelengths.len() - 2);
        let (w0, w1, v0, v1) = (
            wavelengths[idx],
            wavelengths[idx + 1],
            values[idx],
            values[idx + 1],
        );
        let v = ((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1);
        let illum = if d65 { cie_d65(w) } else { 1.0 };
        xyz += cie1931_xyz(w) * v * illum;
    }
    xyz *= (CIE_MAX - CIE_MIN) / STEPS as f64 * CIE_Y_NORMALIZATION;
    let rgb = xyz_to_srgb(xyz);
    if bounded && (rgb.min_element() < 0.0 || rgb.max_element() > 1.0) {
        (rgb.clamp(DVec3::ZERO, DVec3::ONE), true)
    } else if !bounded && rgb.min_element() < 0.0 {
        (rgb.max(DVec3::ZERO), true)
    } else {
        (rgb, false)
    }
}

impl Spectrum {
    /// Parses a `value` attribute: one number (uniform) or `λ:v` tokens separated by commas
    /// and/or whitespace (Mitsuba's `Properties::Spectrum(string_view)`).
    pub fn parse(text: &str) -> Result<Spectrum, String> {
        let tokens: Vec<&str> = text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        if let [t] = tokens.as_slice()
            && !t.contains(':')
        {
            return parse_number(t)
                .map(Spectrum::Uniform)
                .ok_or_else(|| format!("could not parse uniform spectrum value \"{t}\""));
        }
        let mut wavelengths = Vec::with_capacity(tokens.len());
        let mut values = Vec::with_capacity(tokens.len());
        for t in &tokens {
            let mut parts = t.split(':');
            let (Some(a), Some(b), None) = (parts.next(), parts.next(), parts.next()) else {
                return Err(format!(
                    "invalid spectrum value \"{t}\" (expected wavelength:value pairs)"
                ));
            };
            match (parse_number(a), parse_number(b)) {
                (Some(w), Some(v)) => {
                    wavelengths.push(w);
                    values.push(v);
                }
                _ => return Err(format!("could not parse wavelength:value pair \"{t}\"")),
            }
        }
        Spectrum::list(wavelengths, values)
    }

    /// Checks a list as Mitsuba's `Properties::Spectrum` constructor does.
    pub fn list(wavelengths: Vec<f64>, values: Vec<f64>) -> Result<Spectrum, String> {
        if wavelengths.len() < 2 {
            return Err("a spectrum needs at least two wavelength:value pairs".into());
        }
        if let Some(i) = (1..wavelengths.len()).find(|&i| wavelengths[i] <= wavelengths[i - 1]) {
            return Err(format!(
                "wavelengths must be specified in increasing order ({} nm follows {} nm)",
                wavelengths[i],
                wavelengths[i - 1]
            ));
        }
        Ok(Spectrum::List {
            wavelengths,
            values,
        })
    }

    /// Reads a Mitsuba `.spd` file: one `wavelength value` pair per line; lines starting with
    /// `#` and blank lines are skipped (`Properties::Spectrum(const fs::path &)`). Errors
    /// name the line.
    pub fn read_spd(path: &Path) -> crate::Result<Spectrum> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
        Spectrum::parse_spd(&text).map_err(|(line, msg)| crate::Error::parse(path, line, msg))
    }

    /// [`Spectrum::read_spd`] on text; errors are `(line, message)`.
    pub fn parse_spd(text: &str) -> Result<Spectrum, (usize, String)> {
        let (mut wavelengths, mut values) = (Vec::new(), Vec::new());
        for (i, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let mut f = t.split_whitespace();
            let (w, v) = (
                f.next().and_then(parse_number),
                f.next().and_then(parse_number),
            );
            match (w, v, f.next()) {
                (Some(w), Some(v), None) => {
                    wavelengths.push(w);
                    values.push(v);
                }
                _ => {
                    return Err((
                        i + 1,
                        format!("expected \"wavelength value\" (two numbers), got \"{t}\""),
                    ));
                }
            }
        }
        Spectrum::list(wavelengths, values).map_err(|e| (text.lines().count().max(1), e))
    }

    /// The value a plugin sees when it reads this spectrum at `place` (module docs), and
    /// whether Mitsuba would clamp it.
    pub fn convert(&self, place: Place) -> (Converted, bool) {
        match self {
            Spectrum::Uniform(v) => match place {
                Place::Emitter => (
                    Converted::Rgb(xyz_to_srgb(DVec3::ONE).as_vec3().as_dvec3() * *v),
                    false,
                ),
                _ => (Converted::Uniform(*v), false),
            },
            Spectrum::List {
                wavelengths,
                values,
            } => {
                let (rgb, clamped) = match place {
                    Place::Reflectance => list_to_srgb(wavelengths, values, true, true),
                    Place::Unbounded => list_to_srgb(wavelengths, values, false, true),
                    Place::Emitter => list_to_srgb(wavelengths, values, false, false),
                };
                (Converted::Rgb(rgb), clamped)
            }
        }
    }
}

fn parse_number(t: &str) -> Option<f64> {
    t.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat unit reflectance over the whole CIE range is white to within the 1000-step
    /// sum's error (D65 normalisation), and a flat emitter is xyz_to_srgb(1,1,1) · ∫ȳ/∫ȳ.
    #[test]
    fn flat_spectra_are_white_and_equal_energy() {
        let (c, clamped) = list_to_srgb(&[360.0, 830.0], &[1.0, 1.0], true, true);
        assert!(!clamped);
        assert!((c - DVec3::ONE).abs().max_element() < 2e-3, "{c}");
        let (e, _) = list_to_srgb(&[360.0, 830.0], &[1.0, 1.0], false, false);
        assert!(
            (e - xyz_to_srgb(DVec3::ONE)).abs().max_element() < 1e-3,
            "{e}"
        );
    }

    #[test]
    fn parse_rejects_bad_lists() {
        assert!(Spectrum::parse("500:1").is_err());
        assert!(Spectrum::parse("500:1, 400:2").is_err());
        assert!(Spectrum::parse("500:1:2, 600:1").is_err());
        assert!(Spectrum::parse("abc").is_err());
        assert_eq!(Spectrum::parse(" 0.5 ").unwrap(), Spectrum::Uniform(0.5));
        assert_eq!(
            Spectrum::parse("400:0.1 500:0.2,600:0.3").unwrap(),
            Spectrum::List {
                wavelengths: vec![400.0, 500.0, 600.0],
                values: vec![0.1, 0.2, 0.3]
            }
        );
        let e = Spectrum::parse_spd("# c\n400 1\n500 x\n").unwrap_err();
        assert_eq!(e.0, 3);
    }
}
