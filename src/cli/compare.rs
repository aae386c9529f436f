//! `ptlab compare`: error metrics of a render against a reference.

use anyhow::{Result, bail};
use ptlab::film::{exr_io, png_io};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Test image (EXR).
    pub test: PathBuf,
    /// Reference image (EXR).
    pub reference: PathBuf,
    /// Per-pixel standard error of the reference (EXR).
    #[arg(long)]
    pub ref_stderr: Option<PathBuf>,
    /// Per-pixel standard error of the test image (EXR, e.g. from `render --stderr`).
    #[arg(long)]
    pub test_stderr: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a false-colour error image (PNG): z-scores when standard errors are given,
    /// relative error otherwise; blue = test darker, red = brighter.
    #[arg(long)]
    pub error_image: Option<PathBuf>,
}

pub fn compare(a: CompareArgs) -> Result<()> {
    let test = exr_io::read_rgb(&a.test)?;
    let reference = exr_io::read_rgb(&a.reference)?;
    let same = |img: &exr_io::RgbImage, p: &Path| -> Result<()> {
        if (img.width, img.height) != (test.width, test.height) {
            bail!(
                "{}: {}x{} does not match the test image {} ({}x{})",
                p.display(),
                img.width,
                img.height,
                a.test.display(),
                test.width,
                test.height
            );
        }
        Ok(())
    };
    same(&reference, &a.reference)?;
    let load_se = |p: &Option<PathBuf>| -> Result<Option<exr_io::RgbImage>> {
        p.as_ref()
            .map(|p| {
                let img = exr_io::read_rgb(p)?;
                same(&img, p)?;
                Ok(img)
            })
            .transpose()
    };
    let ref_se = load_se(&a.ref_stderr)?;
    let test_se = load_se(&a.test_stderr)?;
    let inputs = ptlab::metrics::Inputs {
        width: test.width,
        height: test.height,
        test: &test.pixels,
        reference: &reference.pixels,
        test_stderr: test_se.as_ref().map(|i| i.pixels.as_slice()),
        ref_stderr: ref_se.as_ref().map(|i| i.pixels.as_slice()),
    };
    let c = ptlab::metrics::compare(&inputs)?;
    if let Some(p) = &a.error_image {
        png_io::write_rgb8(
            p,
            test.width,
            test.height,
            &ptlab::metrics::error_image(&inputs),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        println!("pixels          {}", c.pixels);
        println!("mse             {:.6e}", c.mse);
        println!("rmse            {:.6e}", c.rmse);
        println!("relmse          {:.6e}", c.relmse);
        println!("mape            {:.6e}", c.mape);
        println!("smape           {:.6e}", c.smape);
        println!("mse_corrected   {:.6e}", c.mse_corrected);
        for (ch, name) in ["R", "G", "B"].iter().enumerate() {
            println!(
                "mean {name}          test {:.6} ref {:.6} diff {:+.3e} ± {:.3e} ({:+.2} %)",
                c.mean_test[ch],
                c.mean_ref[ch],
                c.mean_diff[ch],
                c.mean_diff_se[ch],
                100.0 * c.mean_diff[ch] / c.mean_ref[ch].abs().max(1e-12)
            );
        }
        if a.ref_stderr.is_some() || a.test_stderr.is_some() {
            println!("|z| > 3         {:.4} %", 100.0 * c.z_frac_gt3);
            println!("|z| > 5         {:.4} %", 100.0 * c.z_frac_gt5);
            println!(
                "8x8 blocks > 4σ {:.4} % (max |z| {:.2})",
                100.0 * c.block_frac_gt4,
                c.block_z_max
            );
        }
    }
    Ok(())
}
