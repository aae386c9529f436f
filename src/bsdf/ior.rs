//! Named indices of refraction, exactly Mitsuba 3's table (`include/mitsuba/render/ior.h`,
//! `ior_data`: "many values are taken from Hecht, *Optics*, fourth edition", measured
//! between 0 and 20 °C at ≈ 589 nm). The dielectric plugins accept these names wherever a
//! numeric `int_ior`/`ext_ior` is allowed.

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
