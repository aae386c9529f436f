//! Pixels across the boundary: RGB f32 images as little-endian bytes (row-major, top row
//! first, `(H, W, 3)` in numpy), the layout of `film::exr_io::RgbImage::pixels`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// `pixels` as `bytes` of `3·len` little-endian f32.
pub fn rgb_to_bytes<'py>(py: Python<'py>, pixels: &[[f32; 3]]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(pixels.len() * 12);
    for p in pixels {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    PyBytes::new(py, &out)
}

/// `f64` values as little-endian bytes.
pub fn f64_to_bytes<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(v.len() * 8);
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
    PyBytes::new(py, &out)
}

/// The inverse of [`rgb_to_bytes`] for a `width`×`height` image; `what` names the argument
/// in the error.
pub fn rgb_from_bytes(
    what: &str,
    bytes: &[u8],
    width: u32,
    height: u32,
) -> PyResult<Vec<[f32; 3]>> {
    let n = width as usize * height as usize;
    if bytes.len() != n * 12 {
        return Err(PyValueError::new_err(format!(
            "{what}: {} bytes for a {width}x{height} RGB float32 image (expected {})",
            bytes.len(),
            n * 12
        )));
    }
    Ok(bytes
        .chunks_exact(12)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect())
}
