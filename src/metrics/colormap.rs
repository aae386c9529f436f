//! Colour maps for error images.

/// Diverging blue–white–red for `v ∈ [−1, 1]` (negative = blue), linear in sRGB bytes.
pub fn diverging(v: f64) -> [u8; 3] {
    let v = v.clamp(-1.0, 1.0);
    let (lo, hi) = ([59.0, 76.0, 192.0], [180.0, 4.0, 38.0]);
    let white = [245.0, 245.0, 245.0];
    let (a, t) = if v < 0.0 { (lo, -v) } else { (hi, v) };
    let mut out = [0u8; 3];
    for c in 0..3 {
        out[c] = (white[c] + (a[c] - white[c]) * t).round() as u8;
    }
    out
}
