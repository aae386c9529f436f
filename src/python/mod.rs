//! The Python module `ptlab._ptlab` (feature `python`; built by maturin through the root
//! `pyproject.toml`, wrapped by the pure-Python package `python/ptlab/`).
//!
//! The native layer is deliberately thin: every capability calls the same library function
//! the `ptlab` CLI calls (scene loading, the pass loop of `ptlab render`, the
//! `ptlab sampler` tools, `metrics::compare`, `film::exr_io`), so a Python result equals the
//! CLI's bit for bit. Arrays cross the boundary as little-endian `bytes` plus a shape, and
//! the Python package turns them into numpy arrays: PyO3's buffer protocol is not part of
//! the stable ABI before CPython 3.11, and bytes keep one `abi3-py39` wheel for every
//! CPython ≥ 3.9 without a numpy build dependency. Dicts cross as JSON text, the very text
//! the CLI's `--json`/`--stats` writes. See `docs/python.md`.

mod compare;
mod convert;
mod exr;
mod render;
mod sampler;
mod scene;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

create_exception!(
    _ptlab,
    PtlabError,
    PyException,
    "Base class of ptlab's own exceptions."
);
create_exception!(
    _ptlab,
    SceneError,
    PtlabError,
    "A scene that cannot be loaded: the message is the CLI's (`file:line: what was expected`)."
);
create_exception!(
    _ptlab,
    ImageError,
    PtlabError,
    "An image file that cannot be read or written (missing, not an RGB EXR, unwritable)."
);

/// A library error as the Python exception a caller would expect: bad input files are
/// `SceneError` (scene loading) or `ImageError` (EXR I/O) with the CLI's message, invalid
/// parameters are `ValueError`.
pub(crate) fn scene_err(e: crate::Error) -> PyErr {
    match e {
        crate::Error::Invalid(m) => PyValueError::new_err(m),
        other => SceneError::new_err(other.to_string()),
    }
}

pub(crate) fn image_err(e: crate::Error) -> PyErr {
    match e {
        crate::Error::Invalid(m) => PyValueError::new_err(m),
        other => ImageError::new_err(other.to_string()),
    }
}

/// An `anyhow` error from the shared CLI tools (`sampler::tools`): their failures are all
/// bad arguments.
pub(crate) fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pymodule]
fn _ptlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PtlabError", py.get_type::<PtlabError>())?;
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("ImageError", py.get_type::<ImageError>())?;
    m.add("__version__", crate::provenance::CRATE_VERSION)?;
    m.add("GIT_COMMIT", crate::provenance::GIT_COMMIT)?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<render::PyFilm>()?;
    m.add_class::<sampler::PySampler>()?;
    m.add_function(wrap_pyfunction!(scene::load, m)?)?;
    m.add_function(wrap_pyfunction!(sampler::sampler_list, m)?)?;
    m.add_function(wrap_pyfunction!(sampler::sampler_check, m)?)?;
    m.add_function(wrap_pyfunction!(sampler::t_value, m)?)?;
    m.add_function(wrap_pyfunction!(sampler::discrepancy, m)?)?;
    m.add_function(wrap_pyfunction!(sampler::scheduler_list, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(exr::read_exr, m)?)?;
    m.add_function(wrap_pyfunction!(exr::write_exr, m)?)?;
    Ok(())
}
