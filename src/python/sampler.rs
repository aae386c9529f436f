//! `ptlab.Sampler` and the `ptlab sampler` tools (`check`, `tvalue`, `discrepancy`, `list`)
//! as functions. The tools run through `sampler::tools::run` itself with `--json`, so the
//! dicts are the CLI's JSON, key for key.

use super::convert::f64_to_bytes;
use super::value_err;
use crate::sampler::registry::{self, AnySampler};
use crate::sampler::tools::{self, DimList, DimRange, SamplerCommand};
use crate::sampler::{SampleKey, Sampler};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// Runs one `ptlab sampler` subcommand and returns what it printed.
fn run_tool(py: Python<'_>, cmd: SamplerCommand) -> PyResult<String> {
    let out = py
        .detach(|| {
            let mut out = Vec::new();
            tools::run(&cmd, &mut out).map(|()| out)
        })
        .map_err(value_err)?;
    String::from_utf8(out).map_err(value_err)
}

/// A sampler as `ptlab sampler points` configures it (name, randomisation, per-pixel
/// decorrelation — `none` by default for sobol here, as in the CLI —, dimension map, seed).
#[pyclass(frozen, name = "Sampler", module = "ptlab._ptlab")]
pub struct PySampler {
    name: String,
    randomize: Option<String>,
    decorrelation: Option<String>,
    dim_map: Option<String>,
    seed: u64,
    /// The spp the sampler is built for; `points(n)` uses `n` when None (as the CLI).
    spp: Option<u64>,
}

impl PySampler {
    fn build(&self, n: u64) -> PyResult<AnySampler> {
        let cfg = tools::tool_config(
            &self.name,
            &self.randomize,
            &self.decorrelation,
            &self.dim_map,
            self.seed,
            self.spp.unwrap_or(n),
        )
        .map_err(value_err)?;
        registry::build(&cfg).map_err(value_err)
    }
}

#[pymethods]
impl PySampler {
    #[new]
    #[pyo3(signature = (name="sobol".to_string(), randomize=None, decorrelation=None,
        dim_map=None, seed=0, spp=None))]
    fn new(
        name: String,
        randomize: Option<String>,
        decorrelation: Option<String>,
        dim_map: Option<String>,
        seed: u64,
        spp: Option<u64>,
    ) -> PyResult<Self> {
        let s = PySampler {
            name,
            randomize,
            decorrelation,
            dim_map,
            seed,
            spp,
        };
        s.build(s.spp.unwrap_or(16).max(1))?;
        Ok(s)
    }

    /// The sampler's full description (what renders record as `ptlab.sampler`).
    fn describe(&self) -> PyResult<String> {
        Ok(self.build(self.spp.unwrap_or(16).max(1))?.describe())
    }

    /// `n` points of pixel `pixel` in the 0-based dimensions `dims`, as little-endian f64
    /// bytes, row-major `(n, len(dims))`.
    #[pyo3(signature = (n, dims, pixel=(0, 0)))]
    fn points_raw<'py>(
        &self,
        py: Python<'py>,
        n: u64,
        dims: Vec<u32>,
        pixel: (u32, u32),
    ) -> PyResult<Bound<'py, PyBytes>> {
        if n == 0 || dims.is_empty() {
            return Err(PyValueError::new_err(
                "n and the number of dimensions must be at least 1",
            ));
        }
        if n > u32::MAX as u64 + 1 {
            return Err(PyValueError::new_err("n is beyond the 2^32 sample indices"));
        }
        let s = self.build(n.max(1))?;
        let top = dims.iter().max().copied().unwrap_or(0);
        s.validate(n, top + 1)
            .map_err(|e| PyValueError::new_err(format!("`{}`: {e}", s.describe())))?;
        let v = py.detach(|| {
            let mut v = Vec::with_capacity(n as usize * dims.len());
            for i in 0..n {
                let key = SampleKey {
                    pixel: [pixel.0, pixel.1],
                    index: i as u32,
                };
                for &d in &dims {
                    v.push(s.sample_1d(key, d) as f64);
                }
            }
            v
        });
        Ok(f64_to_bytes(py, &v))
    }

    fn __repr__(&self) -> String {
        self.describe()
            .map(|d| format!("ptlab.Sampler({d})"))
            .unwrap_or_else(|e| format!("ptlab.Sampler(<{e}>)"))
    }
}

/// `ptlab sampler list`: `(name, description)` pairs.
#[pyfunction]
pub fn sampler_list() -> Vec<(&'static str, &'static str)> {
    registry::list()
}

/// The shared-memory schedulers `Scene.render(scheduler=…)` accepts: `(name, description)`.
#[pyfunction]
pub fn scheduler_list() -> Vec<(&'static str, &'static str)> {
    crate::sched::registry::list()
        .into_iter()
        .filter(|(n, _)| !n.starts_with("mpi-"))
        .collect()
}

/// `ptlab sampler check --property P --dims FIRST..LAST [--set …] --json [--no-empirical]`:
/// its JSON text. Dimensions are 1-based (Joe–Kuo numbering), as on the command line.
#[pyfunction]
#[pyo3(signature = (property, first, last, sets=Vec::new(), empirical=true))]
pub fn sampler_check(
    py: Python<'_>,
    property: String,
    first: u32,
    last: u32,
    sets: Vec<Vec<u32>>,
    empirical: bool,
) -> PyResult<String> {
    if first == 0 || last < first {
        return Err(PyValueError::new_err(format!(
            "dims {first}..{last}: expected 1-based prefix lengths first ≤ last"
        )));
    }
    let sets = sets
        .into_iter()
        .map(|s| {
            if s.is_empty() || s.contains(&0) {
                Err(PyValueError::new_err(format!(
                    "set {s:?}: expected 1-based dimensions"
                )))
            } else {
                Ok(DimList(s))
            }
        })
        .collect::<PyResult<Vec<_>>>()?;
    run_tool(
        py,
        SamplerCommand::Check {
            property,
            dims: DimRange { first, last },
            sets,
            json: true,
            no_empirical: !empirical,
        },
    )
}

/// `ptlab sampler tvalue --dims I,J --m M --json` (1-based dimensions).
#[pyfunction]
pub fn t_value(py: Python<'_>, dims: Vec<u32>, m: u32) -> PyResult<String> {
    if dims.len() != 2 || dims.contains(&0) {
        return Err(PyValueError::new_err(format!(
            "dims {dims:?}: expected two 1-based dimensions (i, j)"
        )));
    }
    run_tool(
        py,
        SamplerCommand::Tvalue {
            dims: DimList(dims),
            m,
            json: true,
        },
    )
}

/// `ptlab sampler discrepancy --sampler S --n N --dims D --json`.
#[pyfunction]
#[pyo3(signature = (sampler, n, dims, randomize=None, seed=0))]
pub fn discrepancy(
    py: Python<'_>,
    sampler: String,
    n: u64,
    dims: u32,
    randomize: Option<String>,
    seed: u64,
) -> PyResult<String> {
    run_tool(
        py,
        SamplerCommand::Discrepancy {
            sampler,
            randomize,
            n,
            dims,
            seed,
            json: true,
        },
    )
}
