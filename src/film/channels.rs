//! A film of named scalar channels (the `aov` integrator's AOVs): per pixel and channel
//! the sum and sum of squares of its samples, every pixel holding the same number of them.
//!
//! The RGB film ([`super::Film`]) stays as it is — its accumulator is the hot path of
//! every scheduler — and the extra channels live here, beside it, until they are written.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelFilm {
    pub width: u32,
    pub height: u32,
    pub names: Vec<String>,
    /// Samples per pixel summed.
    pub count: u32,
    /// Row-major pixels, `names.len()` values each.
    pub sum: Vec<f64>,
    pub sum_sq: Vec<f64>,
}

impl ChannelFilm {
    pub fn new(width: u32, height: u32, names: Vec<String>) -> Self {
        let n = width as usize * height as usize * names.len();
        ChannelFilm {
            width,
            height,
            names,
            count: 0,
            sum: vec![0.0; n],
            sum_sq: vec![0.0; n],
        }
    }

    pub fn channels(&self) -> usize {
        self.names.len()
    }

    /// Pixel means of channel `c`, row-major (0 where no samples were added).
    pub fn mean_channel(&self, c: usize) -> Vec<f32> {
        let n = self.count.max(1) as f64;
        self.sum
            .iter()
            .skip(c)
            .step_by(self.channels())
            .map(|s| (s / n) as f32)
            .collect()
    }

    /// Per-pixel standard error of the mean of channel `c` (sample variance / count, as
    /// [`super::PixelAccum::std_error`]).
    pub fn std_error_channel(&self, c: usize) -> Vec<f32> {
        let k = self.channels();
        let n = self.count as f64;
        (0..self.width as usize * self.height as usize)
            .map(|p| {
                if self.count < 2 {
                    return 0.0;
                }
                let mean = self.sum[p * k + c] / n;
                let var = ((self.sum_sq[p * k + c] - n * mean * mean) / (n - 1.0)).max(0.0);
                (var / n).sqrt() as f32
            })
            .collect()
    }

    /// FNV-1a hash of the exact sums (equal ⇔ bit-identical), as [`super::Film::hash`].
    pub fn hash(&self) -> u64 {
        let mut h = crate::scene::Fnv1a::default();
        for (s, q) in self.sum.iter().zip(&self.sum_sq) {
            h.update(&s.to_bits().to_le_bytes());
            h.update(&q.to_bits().to_le_bytes());
        }
        h.update(&self.count.to_le_bytes());
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_and_standard_errors_per_channel() {
        let mut f = ChannelFilm::new(2, 1, vec!["a".into(), "b".into()]);
        // Pixel 0: a = {1, 3}, b = {2, 2}; pixel 1: a = {0, 0}, b = {5, 7}.
        f.count = 2;
        f.sum = vec![4.0, 4.0, 0.0, 12.0];
        f.sum_sq = vec![10.0, 8.0, 0.0, 74.0];
        assert_eq!(f.mean_channel(0), [2.0, 0.0]);
        assert_eq!(f.mean_channel(1), [2.0, 6.0]);
        assert_eq!(f.std_error_channel(0), [1.0, 0.0]);
        assert_eq!(f.std_error_channel(1), [0.0, 1.0]);
    }
}
