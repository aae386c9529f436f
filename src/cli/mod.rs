//! The `ptlab` subcommands (binary-only code; the library holds everything reusable).

pub mod compare;
pub mod info;
#[cfg(feature = "mpi")]
pub mod mpi_render;
pub mod render;

use anyhow::{Context, Result};
use ptlab::film::{Film, exr_io, png_io};
use ptlab::provenance::RenderProvenance;
use std::path::Path;

/// `-D name=value` pairs.
pub fn parse_defines(defs: &[String]) -> Result<Vec<(String, String)>> {
    defs.iter()
        .map(|d| {
            d.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.to_string()))
                .with_context(|| format!("-D expects NAME=VALUE, got `{d}`"))
        })
        .collect()
}

/// `WxH`.
pub fn parse_res(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got `{s}`"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in `{s}`"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in `{s}`"))?;
    if w == 0 || h == 0 || w > 65536 || h > 65536 {
        return Err(format!(
            "resolution `{s}` out of range (1..=65536 per axis)"
        ));
    }
    Ok((w, h))
}

/// Writes the EXR (f32 + provenance), and the optional standard-error EXR and PNG preview.
pub fn write_images(
    output: &Path,
    stderr_out: Option<&Path>,
    png: Option<&Path>,
    film: &Film,
    prov: &RenderProvenance,
) -> Result<()> {
    let attrs = prov.attributes();
    let rgb = film.to_rgb();
    exr_io::write_rgb(output, film.width, film.height, &rgb, &attrs)?;
    if let Some(p) = stderr_out {
        exr_io::write_rgb(p, film.width, film.height, &film.to_stderr_rgb(), &attrs)?;
    }
    if let Some(p) = png {
        png_io::write_preview(p, film.width, film.height, &rgb, 1.0)?;
    }
    Ok(())
}

/// Writes statistics JSON atomically with the render's provenance added as `provenance`.
pub fn write_stats(
    path: &Path,
    stats: impl serde::Serialize,
    prov: &RenderProvenance,
) -> Result<()> {
    let mut v = serde_json::to_value(stats)?;
    if let serde_json::Value::Object(map) = &mut v {
        map.insert("provenance".into(), serde_json::to_value(prov)?);
    }
    let text = serde_json::to_vec_pretty(&v)?;
    ptlab::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| ptlab::Error::io(path, e))
    })?;
    Ok(())
}
