//! Named indices of refraction, exactly Mitsuba 3's table (`include/mitsuba/render/ior.h`,
//! `ior_data`: "many values are taken from Hecht, *Optics*, fourth edition", measured
//! between 0 and 20 °C at ≈ 589 nm). The dielectric plugins accept these names wherever a
//! numeric `int_ior`/`ext_ior` is allowed.

use crate::scene::props::{Props, Value};

/// `(name, IOR)` in Mitsuba's order (its error message lists them in this order).
pub const IOR_DATA: [(&str, f32); 23] = [
    ("vacuum", 1.0),
    ("helium", 1.000_036),
    ("hydrogen", 1.000_132),
    ("air", 1.000_277),
    ("carbon dioxide", 1.000_45),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.520_45),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// Mitsuba's `lookup_ior(name)`: case-insensitive exact match; `None` for unknown names
/// (Mitsuba raises an error listing the valid choices — see [`ior_names`]).
pub fn lookup_ior(name: &str) -> Option<f32> {
    let lower = name.to_lowercase();
    IOR_DATA.iter().find(|(n, _)| *n == lower).map(|&(_, v)| v)
}

/// The valid names, comma-separated, for error messages.
pub fn ior_names() -> String {
    IOR_DATA
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

// ---------------------------------------------------------------- parameters

/// An index of refraction as Mitsuba's `lookup_ior(props, name, default)`
/// (`include/mitsuba/render/ior.h`): a `<float>`, or a `<string>` naming an entry of
/// [`IOR_DATA`] (case-insensitive); absent means the named `default`. Returned in f32, as
/// Mitsuba's `ScalarFloat`.
pub(crate) fn ior_param(p: &Props<'_>, name: &'static str, default: &str) -> crate::Result<f32> {
    let Some(prop) = p.get(name) else {
        return Ok(lookup_ior(default).expect("default IOR names are in the table"));
    };
    match &prop.value {
        Value::Float(v) => Ok(*v as f32),
        Value::Str(s) => lookup_ior(s).ok_or_else(|| {
            p.err_at(
                prop,
                format!(
                    "unable to find an IOR value for \"{}\"; valid choices are: {}",
                    s.to_lowercase(),
                    ior_names()
                ),
            )
        }),
        other => Err(p.err_at(
            prop,
            format!(
                "parameter \"{name}\" must be a <float> or a <string> naming a material, but a {} was given",
                other.type_name()
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_of_the_dielectric_plugins() {
        assert_eq!(lookup_ior("bk7"), Some(1.5046));
        assert_eq!(lookup_ior("BK7"), Some(1.5046));
        assert_eq!(lookup_ior("air"), Some(1.000_277));
        assert_eq!(lookup_ior("Water Ice"), Some(1.31));
        assert_eq!(lookup_ior("glass"), None);
    }
}
