//! The `ptlab` subcommands (binary-only code; the library holds everything reusable).

pub mod compare;
pub mod info;
#[cfg(feature = "mpi")]
pub mod mpi_render;
pub mod render;

use anyhow::{Context, Result};
use ptlab::film::channels::ChannelFilm;
use ptlab::film::{Film, exr_io, png_io};
use ptlab::kernel::aov::AovDesc;
use ptlab::provenance::RenderProvenance;
use ptlab::sampler::AnySampler;
use ptlab::scene::Scene;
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

/// The `aov` integrator's AOV pass over samples `0..spp` ([`ptlab::kernel::aov::render_aovs`]),
/// paired with its description; `None` for the other integrators.
pub fn aov_pass(
    scene: &Scene,
    sampler: &AnySampler,
    spp: u32,
    threads: usize,
) -> Result<Option<(AovDesc, ChannelFilm)>> {
    let film = ptlab::kernel::aov::render_aovs(scene, sampler, 0..spp, threads)?;
    Ok(scene.integrator().aov.clone().zip(film))
}

/// Writes the EXR (f32 + provenance), and the optional standard-error EXR and PNG preview.
/// With the `aov` integrator's channels (`aov`), both EXRs hold every channel under
/// Mitsuba's names ([`ptlab::kernel::aov::assemble`]: `R, G, B`, `<inner>.R … .A`, the
/// AOVs); the PNG stays the RGB image.
pub fn write_images(
    output: &Path,
    stderr_out: Option<&Path>,
    png: Option<&Path>,
    film: &Film,
    prov: &RenderProvenance,
    aov: Option<&(AovDesc, ChannelFilm)>,
) -> Result<()> {
    let attrs = prov.attributes();
    let rgb = film.to_rgb();
    let write = |path: &Path, rgb: &[[f32; 3]], stderr: bool| -> Result<()> {
        match aov {
            Some((desc, aovs)) => {
                let (names, values) = ptlab::kernel::aov::assemble(desc, rgb, aovs, stderr);
                let channels: Vec<(String, Vec<f32>)> = names.into_iter().zip(values).collect();
                let mut attrs = attrs.clone();
                attrs.push(("ptlab.channels".into(), desc.channel_names().join(",")));
                exr_io::write_channels(path, film.width, film.height, &channels, &attrs)?;
            }
            None => exr_io::write_rgb(path, film.width, film.height, rgb, &attrs)?,
        }
        Ok(())
    };
    write(output, &rgb, false)?;
    if let Some(p) = stderr_out {
        write(p, &film.to_stderr_rgb(), true)?;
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
