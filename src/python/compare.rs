//! `ptlab.compare`: `metrics::compare` on images given as arrays (the Python package reads
//! EXR paths with `read_exr` first), returning the JSON `ptlab compare --json` prints.

use super::convert::rgb_from_bytes;
use super::value_err;
use crate::metrics::{Inputs, compare as metrics_compare};
use pyo3::prelude::*;

/// `(width, height)` and the four images as RGB f32 bytes; JSON text of the comparison.
#[pyfunction]
#[pyo3(signature = (width, height, test, reference, test_stderr=None, ref_stderr=None))]
pub fn compare(
    py: Python<'_>,
    width: u32,
    height: u32,
    test: Vec<u8>,
    reference: Vec<u8>,
    test_stderr: Option<Vec<u8>>,
    ref_stderr: Option<Vec<u8>>,
) -> PyResult<String> {
    let test = rgb_from_bytes("test", &test, width, height)?;
    let reference = rgb_from_bytes("ref", &reference, width, height)?;
    let test_se = test_stderr
        .map(|b| rgb_from_bytes("test_stderr", &b, width, height))
        .transpose()?;
    let ref_se = ref_stderr
        .map(|b| rgb_from_bytes("ref_stderr", &b, width, height))
        .transpose()?;
    let c = py
        .detach(|| {
            metrics_compare(&Inputs {
                width,
                height,
                test: &test,
                reference: &reference,
                test_stderr: test_se.as_deref(),
                ref_stderr: ref_se.as_deref(),
            })
        })
        .map_err(value_err)?;
    serde_json::to_string_pretty(&c).map_err(value_err)
}
