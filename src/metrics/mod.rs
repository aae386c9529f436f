//! Image error metrics against a reference, with the reference's own noise accounted for.
//!
//! Definitions (per pixel and channel, averaged over all of them; `x` test, `r` reference):
//! * MSE `(x − r)²`, RMSE `√MSE`;
//! * relMSE `(x − r)² / (r² + ε)` with ε = 0.01 (pbrt-v4 `imgtool diff --metric relmse`;
//!   Rousselle et al. 2011);
//! * MAPE `|x − r| / (|r| + ε)`; SMAPE `2|x − r| / (|x| + |r| + ε)`;
//! * noise-floor-corrected MSE: `MSE − mean(σ_ref²)` — a reference made of finitely many
//!   samples has variance σ_ref² per pixel, which any test image inherits as apparent error;
//!   subtracting its expectation leaves the part of the error that is the test's own;
//! * z-score `(x − r) / √(σ_test² + σ_ref² + (δ·|r|)²)` where standard errors are known,
//!   with δ = [`ROUNDING`]: pixels that every sample covers identically (a directly visible
//!   light) have σ = 0, and f32 accumulation differences between renderers must not count as
//!   infinitely significant;
//! * per-channel image-mean difference with its standard error `√Σ(σ_test² + σ_ref²) / N`
//!   (or, without standard errors, the spread of the per-pixel differences / √N).

pub mod colormap;

use serde::{Deserialize, Serialize};

/// ε of relMSE / MAPE / SMAPE.
pub const EPSILON: f64 = 0.01;

/// Relative floor on a pixel's standard error in z-scores: f32 rounding of images (Mitsuba
/// averages f32 passes; 0.8 comes back as 0.8000019) is ~1e-6 relative.
pub const ROUNDING: f64 = 1e-5;

/// Images to compare: same size, RGB; standard-error images optional.
pub struct Inputs<'a> {
    pub width: u32,
    pub height: u32,
    pub test: &'a [[f32; 3]],
    pub reference: &'a [[f32; 3]],
    pub test_stderr: Option<&'a [[f32; 3]]>,
    pub ref_stderr: Option<&'a [[f32; 3]]>,
}

/// The result of [`compare`]; these are also `ptlab compare --json`'s keys.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Comparison {
    pub mse: f64,
    pub rmse: f64,
    pub relmse: f64,
    pub mape: f64,
    pub smape: f64,
    pub mse_corrected: f64,
    pub mean_test: [f64; 3],
    pub mean_ref: [f64; 3],
    pub mean_diff: [f64; 3],
    pub mean_diff_se: [f64; 3],
    /// Fraction of pixel-channels with |z| > 3 and > 5 (0 without standard errors).
    pub z_frac_gt3: f64,
    pub z_frac_gt5: f64,
    /// Fraction of 8×8 blocks (per channel) whose mean difference is beyond 4σ.
    pub block_frac_gt4: f64,
    /// Largest |z| of any 8×8 block mean.
    pub block_z_max: f64,
    pub pixels: u64,
}

fn check_len(name: &str, v: &[[f32; 3]], n: usize) -> crate::Result<()> {
    if v.len() != n {
        return Err(crate::Error::Invalid(format!(
            "{name} has {} pixels, expected {n} (same size as the test image)",
            v.len()
        )));
    }
    Ok(())
}

/// Side of the blocks the regional bias check averages over.
pub const BLOCK: u32 = 8;

pub fn compare(inp: &Inputs) -> crate::Result<Comparison> {
    let n = inp.width as usize * inp.height as usize;
    check_len("test image", inp.test, n)?;
    check_len("reference image", inp.reference, n)?;
    if let Some(s) = inp.test_stderr {
        check_len("test standard-error image", s, n)?;
    }
    if let Some(s) = inp.ref_stderr {
        check_len("reference standard-error image", s, n)?;
    }
    let have_se = inp.test_stderr.is_some() || inp.ref_stderr.is_some();
    let var_at = |i: usize, c: usize| -> f64 {
        let t = inp.test_stderr.map_or(0.0, |s| s[i][c] as f64);
        let r = inp.ref_stderr.map_or(0.0, |s| s[i][c] as f64);
        let floor = ROUNDING * inp.reference[i][c].abs() as f64;
        t * t + r * r + floor * floor
    };
    let (mut se, mut rel, mut ape, mut sape, mut ref_var) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut st, mut sr, mut sv) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let (mut sd, mut sd2) = ([0.0f64; 3], [0.0f64; 3]);
    let (mut gt3, mut gt5) = (0u64, 0u64);
    for i in 0..n {
        for c in 0..3 {
            let x = inp.test[i][c] as f64;
            let r = inp.reference[i][c] as f64;
            let d = x - r;
            se += d * d;
            rel += d * d / (r * r + EPSILON);
            ape += d.abs() / (r.abs() + EPSILON);
            sape += 2.0 * d.abs() / (x.abs() + r.abs() + EPSILON);
            if let Some(s) = inp.ref_stderr {
                ref_var += (s[i][c] as f64).powi(2);
            }
            st[c] += x;
            sr[c] += r;
            sd[c] += d;
            sd2[c] += d * d;
            let v = var_at(i, c);
            sv[c] += v;
            if v > 0.0 {
                let z = d.abs() / v.sqrt();
                gt3 += (z > 3.0) as u64;
                gt5 += (z > 5.0) as u64;
            }
        }
    }
    let m = (3 * n) as f64;
    let nf = n as f64;
    let mut mean_diff_se = [0.0; 3];
    for c in 0..3 {
        mean_diff_se[c] = if have_se {
            sv[c].sqrt() / nf
        } else {
            let mean = sd[c] / nf;
            ((sd2[c] / nf - mean * mean).max(0.0) / nf).sqrt()
        };
    }
    // Regional bias: 8×8 block means of the difference, against their propagated σ.
    let (mut blocks, mut blocks_gt4, mut block_z_max) = (0u64, 0u64, 0.0f64);
    if have_se {
        for by in (0..inp.height).step_by(BLOCK as usize) {
            for bx in (0..inp.width).step_by(BLOCK as usize) {
                for c in 0..3 {
                    let (mut d, mut v) = (0.0, 0.0);
                    for y in by..(by + BLOCK).min(inp.height) {
                        for x in bx..(bx + BLOCK).min(inp.width) {
                            let i = (y * inp.width + x) as usize;
                            d += inp.test[i][c] as f64 - inp.reference[i][c] as f64;
                            v += var_at(i, c);
                        }
                    }
                    if v > 0.0 {
                        let z = d.abs() / v.sqrt();
                        blocks += 1;
                        blocks_gt4 += (z > 4.0) as u64;
                        block_z_max = block_z_max.max(z);
                    }
                }
            }
        }
    }
    let mse = se / m;
    Ok(Comparison {
        mse,
        rmse: mse.sqrt(),
        relmse: rel / m,
        mape: ape / m,
        smape: sape / m,
        mse_corrected: mse - ref_var / m,
        mean_test: st.map(|s| s / nf),
        mean_ref: sr.map(|s| s / nf),
        mean_diff: sd.map(|s| s / nf),
        mean_diff_se,
        z_frac_gt3: gt3 as f64 / m,
        z_frac_gt5: gt5 as f64 / m,
        block_frac_gt4: if blocks > 0 {
            blocks_gt4 as f64 / blocks as f64
        } else {
            0.0
        },
        block_z_max,
        pixels: n as u64,
    })
}

/// Per-pixel false-colour error: the z-score (±5σ full scale) when standard errors are
/// known, otherwise the relative error `(x − r)/(|r| + ε)` (±0.5 full scale); averaged over
/// channels, mapped blue (test too dark) – white – red (too bright).
pub fn error_image(inp: &Inputs) -> Vec<u8> {
    let n = inp.width as usize * inp.height as usize;
    let mut out = Vec::with_capacity(n * 3);
    for i in 0..n {
        let mut e = 0.0;
        for c in 0..3 {
            let d = inp.test[i][c] as f64 - inp.reference[i][c] as f64;
            let t = inp.test_stderr.map_or(0.0, |s| s[i][c] as f64);
            let r = inp.ref_stderr.map_or(0.0, |s| s[i][c] as f64);
            let v = t * t + r * r;
            e += if inp.test_stderr.is_some() || inp.ref_stderr.is_some() {
                if v > 0.0 { d / v.sqrt() / 5.0 } else { 0.0 }
            } else {
                d / (inp.reference[i][c].abs() as f64 + EPSILON) / 0.5
            };
        }
        out.extend_from_slice(&colormap::diverging((e / 3.0).clamp(-1.0, 1.0)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs<'a>(t: &'a [[f32; 3]], r: &'a [[f32; 3]], se: Option<&'a [[f32; 3]]>) -> Inputs<'a> {
        Inputs {
            width: t.len() as u32,
            height: 1,
            test: t,
            reference: r,
            test_stderr: None,
            ref_stderr: se,
        }
    }

    /// Hand-computed values for a two-pixel image.
    #[test]
    fn metrics_match_hand_computation() {
        let t = [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]];
        let r = [[0.5, 0.5, 0.5], [0.0, 0.0, 0.0]];
        let c = compare(&inputs(&t, &r, None)).unwrap();
        assert!((c.mse - 0.125).abs() < 1e-12);
        assert!((c.relmse - 0.5 * 0.25 / 0.26).abs() < 1e-12);
        assert!((c.mape - 0.5 * 0.5 / 0.51).abs() < 1e-12);
        assert!((c.smape - 0.5 * 1.0 / 1.51).abs() < 1e-12);
        assert!((c.mean_diff[0] - 0.25).abs() < 1e-12);
    }

    /// The noise-floor correction removes the reference's variance exactly: a "test" equal
    /// to the truth, against a reference with known σ, has corrected MSE ≈ 0.
    #[test]
    fn noise_floor_correction_is_unbiased() {
        let n = 20000;
        let sigma = 0.1f32;
        let truth = vec![[1.0f32; 3]; n];
        use crate::sampler::Sampler;
        let rng = crate::sampler::Independent::new(5);
        let noisy: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let k = crate::sampler::SampleKey {
                    pixel: [i as u32, 0],
                    index: 0,
                };
                let g = |d: u32| -> f32 {
                    // Box–Muller from two uniforms.
                    let u1: f32 = rng.sample_1d(k, d).max(1e-7);
                    let u2: f32 = rng.sample_1d(k, d + 1);
                    1.0 + sigma * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f32::consts::PI * u2).cos()
                };
                [g(0), g(2), g(4)]
            })
            .collect();
        let se = vec![[sigma; 3]; n];
        let c = compare(&Inputs {
            width: n as u32,
            height: 1,
            test: &truth,
            reference: &noisy,
            test_stderr: None,
            ref_stderr: Some(&se),
        })
        .unwrap();
        assert!((c.mse - 0.01).abs() < 0.001, "mse {}", c.mse);
        assert!(
            c.mse_corrected.abs() < 0.0005,
            "corrected {}",
            c.mse_corrected
        );
        // ~0.27 % of a normal sample lies beyond 3σ.
        assert!((c.z_frac_gt3 - 0.0027).abs() < 0.002, "{}", c.z_frac_gt3);
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let t = [[0.0f32; 3]; 2];
        let r = [[0.0f32; 3]; 3];
        let e = compare(&inputs(&t, &r, None)).unwrap_err().to_string();
        assert!(
            e.contains("reference image has 3 pixels, expected 2"),
            "{e}"
        );
    }
}
