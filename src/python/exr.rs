//! `ptlab.read_exr` / `ptlab.write_exr`: `film::exr_io` (f32 RGB, ZIP, text attributes,
//! atomic write) — the files `ptlab render` writes and `ptlab compare` reads.

use super::convert::{rgb_from_bytes, rgb_to_bytes};
use super::{ImageError, image_err};
use crate::film::exr_io;
use crate::provenance::{CRATE_VERSION, GIT_COMMIT};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;

/// `(width, height, rgb bytes, [(attribute, text)])` of the first RGB(A) layer.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn read_exr<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(u32, u32, Bound<'py, PyBytes>, Vec<(String, String)>)> {
    let img = py.detach(|| exr_io::read_rgb(&path)).map_err(image_err)?;
    Ok((
        img.width,
        img.height,
        rgb_to_bytes(py, &img.pixels),
        img.attributes,
    ))
}

/// Writes RGB f32 bytes with `attributes` as text attributes; `ptlab.git_commit` and
/// `ptlab.crate_version` are added when absent, so every file says which build wrote it.
#[pyfunction]
pub fn write_exr(
    py: Python<'_>,
    path: PathBuf,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    mut attributes: Vec<(String, String)>,
) -> PyResult<()> {
    let px = rgb_from_bytes("array", &rgb, width, height)?;
    for (k, v) in [
        ("ptlab.git_commit", GIT_COMMIT),
        ("ptlab.crate_version", CRATE_VERSION),
    ] {
        if !attributes.iter().any(|(a, _)| a == k) {
            attributes.push((k.into(), v.into()));
        }
    }
    py.detach(|| {
        // An output that cannot be written is a file problem, whatever the variant.
        crate::film::check_writable(&path).map_err(|e| ImageError::new_err(e.to_string()))?;
        exr_io::write_rgb(&path, width, height, &px, &attributes).map_err(image_err)
    })
}
