//! What travels between ranks: pixel accumulators as f64 words (exact: the counts are
//! integers far below 2⁵³), and job headers.

use crate::film::PixelAccum;

/// f64 words per pixel: sum[3], sum_sq[3], count, dropped.
pub const WORDS_PER_PIXEL: usize = 8;

pub fn encode_pixels(px: &[PixelAccum], out: &mut Vec<f64>) {
    for p in px {
        out.extend_from_slice(&p.sum);
        out.extend_from_slice(&p.sum_sq);
        out.push(p.count as f64);
        out.push(p.dropped as f64);
    }
}

pub fn decode_pixels(words: &[f64], out: &mut Vec<PixelAccum>) {
    out.clear();
    for w in words.chunks_exact(WORDS_PER_PIXEL) {
        out.push(PixelAccum {
            sum: [w[0], w[1], w[2]],
            sum_sq: [w[3], w[4], w[5]],
            count: w[6] as u32,
            dropped: w[7] as u32,
        });
    }
}

/// Compact display formats for interactive frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FrameFormat {
    /// f32 RGB of the current pixel means (12 bytes/pixel).
    F32,
    /// IEEE half floats (6 bytes/pixel).
    F16,
    /// RGBA IEEE half floats (8 bytes/pixel, alpha 1): Cycles' `DisplayBuffer::rgba_half`
    /// (`device_vector<half4>`, used when the display is linear, `half_float = linear`),
    /// which CyclesPhi's interactive kernel fills (`omp_convert_to_half_float`) and gathers.
    Half4,
    /// 8-bit sRGB display pixels, like the slides' `film_convert_byte` (3 bytes/pixel).
    U8,
}

impl std::str::FromStr for FrameFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f32" => Ok(FrameFormat::F32),
            "f16" => Ok(FrameFormat::F16),
            "u8" => Ok(FrameFormat::U8),
            "half4" => Ok(FrameFormat::Half4),
            _ => Err(format!(
                "frame format must be f32, f16, half4 or u8, not `{s}`"
            )),
        }
    }
}

impl FrameFormat {
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            FrameFormat::F32 => 12,
            FrameFormat::F16 => 6,
            FrameFormat::Half4 => 8,
            FrameFormat::U8 => 3,
        }
    }

    /// Encodes the means of `px` into `out` (bytes).
    pub fn encode(self, px: &[PixelAccum], out: &mut Vec<u8>) {
        out.clear();
        for p in px {
            let m = p.mean();
            for v in m {
                let v = v as f32;
                match self {
                    FrameFormat::F32 => out.extend_from_slice(&v.to_le_bytes()),
                    FrameFormat::F16 | FrameFormat::Half4 => {
                        out.extend_from_slice(&f32_to_f16(v).to_le_bytes())
                    }
                    FrameFormat::U8 => out.push(
                        (crate::film::png_io::linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5)
                            as u8,
                    ),
                }
            }
            if self == FrameFormat::Half4 {
                out.extend_from_slice(&f32_to_f16(1.0).to_le_bytes());
            }
        }
    }
}

/// Round-to-nearest-even f32 → IEEE 754 binary16 (overflow → ∞, NaN kept).
pub fn f32_to_f16(v: f32) -> u16 {
    let b = v.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32;
    let man = b & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = 1u32 << (shift - 1);
        let rounded = (m + half - 1 + ((m >> shift) & 1)) >> shift;
        return sign | rounded as u16;
    }
    let rounded = man + 0xfff + ((man >> 13) & 1);
    if rounded & 0x80_0000 != 0 {
        let e = e + 1;
        if e >= 0x1f {
            return sign | 0x7c00;
        }
        return sign | ((e as u16) << 10);
    }
    sign | ((e as u16) << 10) | (rounded >> 13) as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_round_trip_exactly() {
        let mut p = PixelAccum::default();
        p.add(crate::math::Rgb::new(0.1, 1e-7, 3e5));
        p.add(crate::math::Rgb::new(f32::NAN, 0.0, 0.0));
        let mut w = Vec::new();
        encode_pixels(&[p, PixelAccum::default()], &mut w);
        let mut back = Vec::new();
        decode_pixels(&w, &mut back);
        assert_eq!(back, vec![p, PixelAccum::default()]);
    }

    /// Known binary16 encodings (IEEE 754-2008 table values).
    #[test]
    fn half_float_encoding() {
        assert_eq!(f32_to_f16(1.0), 0x3c00);
        assert_eq!(f32_to_f16(-2.0), 0xc000);
        assert_eq!(f32_to_f16(65504.0), 0x7bff);
        assert_eq!(f32_to_f16(1e6), 0x7c00);
        assert_eq!(f32_to_f16(0.0), 0);
        assert_eq!(f32_to_f16(5.960_464_5e-8), 0x0001);
        assert_eq!(f32_to_f16(0.333_333_34), 0x3555);
    }
}
