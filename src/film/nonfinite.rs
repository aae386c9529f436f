//! When a render's non-finite samples mean the image is wrong.
//!
//! The kernel drops every sample whose radiance is NaN or infinite ([`super::PixelAccum::add`]
//! counts it per pixel), as Mitsuba's and Cycles' films do, so that one numerical accident
//! cannot poison a pixel. Dropping is only harmless while such samples are rare: a scene
//! value that overflows (an emitter's radiance near `f32::MAX`), a NaN in a texture, or a
//! degenerate configuration makes *every* path that meets it non-finite, and the "render"
//! silently becomes a dark or black image. [`NonfiniteCheck`] tells the two apart.
//!
//! The rule: a render is refused when more than [`MAX_NONFINITE_FRACTION`] of its samples
//! were non-finite, or when any were and every other sample was zero (a black image). 10⁻³
//! is far above what a correct scene produces (grazing-angle round-off yields perhaps one in
//! 10⁷ samples) and far below what a scene fault produces (every sample that sees the faulty
//! light or texture — typically tens of percent); dropping 10⁻³ of the samples biases a
//! pixel by at most that fraction of its value, below the Monte Carlo noise of any
//! practical sample count. The count comes from the final film (per-pixel counters, merged
//! in pixel order), so it is the same for every scheduler, thread count and MPI rank count.

use super::Film;

/// The largest fraction of non-finite samples a render may have and still be written.
pub const MAX_NONFINITE_FRACTION: f64 = 1e-3;

/// Non-finite samples of a finished film.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NonfiniteCheck {
    /// Samples dropped as NaN or infinite.
    pub dropped: u64,
    /// All samples, finite or not.
    pub samples: u64,
    /// Every finite sample was exactly zero (or there was none).
    pub black: bool,
}

impl NonfiniteCheck {
    pub fn of(film: &Film) -> NonfiniteCheck {
        let mut c = NonfiniteCheck {
            dropped: 0,
            samples: 0,
            black: true,
        };
        for p in &film.pixels {
            c.dropped += p.dropped as u64;
            c.samples += p.dropped as u64 + p.count as u64;
            c.black &= p.sum == [0.0; 3];
        }
        c
    }

    /// Whether the image should be refused (see the module documentation).
    pub fn excessive(&self) -> bool {
        self.dropped > 0
            && (self.black || self.dropped as f64 > MAX_NONFINITE_FRACTION * self.samples as f64)
    }

    /// `Err` with the count, the fraction and the likely causes when [`excessive`].
    ///
    /// [`excessive`]: NonfiniteCheck::excessive
    pub fn check(&self) -> crate::Result<()> {
        if !self.excessive() {
            return Ok(());
        }
        let why = if self.black {
            "and the rest of the image is black".to_string()
        } else {
            format!(
                "more than ptlab's limit of {} % of the samples",
                100.0 * MAX_NONFINITE_FRACTION
            )
        };
        Err(crate::Error::Invalid(format!(
            "{} of {} samples ({:.3} %) had non-finite (NaN or infinite) radiance and were dropped, {why}; \
             the likely cause is a scene value that overflows single precision once multiplied \
             along a path (an emitter's radiance or a texture near 3.4e38), a NaN or infinity in a \
             texture or mesh attribute, or a degenerate material; fix the scene, or pass \
             --allow-nonfinite to write the image with these samples dropped",
            self.dropped,
            self.samples,
            100.0 * self.dropped as f64 / self.samples.max(1) as f64
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    fn film_with(finite: &[f32], nonfinite: usize) -> Film {
        let mut f = Film::new(2, 1);
        for &v in finite {
            f.pixels[0].add(Rgb::splat(v));
        }
        for _ in 0..nonfinite {
            f.pixels[1].add(Rgb::splat(f32::NAN));
        }
        f
    }

    /// The threshold is "more than 1e-3 of the samples", any non-finite sample in an
    /// otherwise black image is refused, and a clean film always passes.
    #[test]
    fn refuses_above_the_fraction_or_when_black() {
        let ok = NonfiniteCheck::of(&film_with(&vec![1.0; 1999], 2));
        assert_eq!((ok.dropped, ok.samples, ok.black), (2, 2001, false));
        assert!(!ok.excessive(), "2 of 2001 is below 1e-3");
        let bad = NonfiniteCheck::of(&film_with(&vec![1.0; 1998], 3));
        assert!(bad.excessive(), "3 of 2001 is above 1e-3");
        let e = bad.check().unwrap_err().to_string();
        assert!(e.starts_with("3 of 2001 samples"), "{e}");
        assert!(e.contains("--allow-nonfinite"), "{e}");
        let black = NonfiniteCheck::of(&film_with(&vec![0.0; 100_000], 1));
        assert!(black.black && black.excessive());
        assert!(black.check().unwrap_err().to_string().contains("black"));
        assert!(NonfiniteCheck::of(&film_with(&[], 0)).check().is_ok());
        assert!(NonfiniteCheck::of(&film_with(&[0.0; 4], 0)).check().is_ok());
    }
}
