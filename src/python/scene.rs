//! `ptlab.load` and `ptlab.Scene`: a loaded scene description (what `ptlab info` reports),
//! built into a render-ready scene on first render and kept for the next ones.

use super::render::{self, PyFilm, RenderOptions};
use super::scene_err;
use crate::accel::Backend;
use crate::scene::{self, Scene, SceneDesc};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// The overrides a built scene was made with: a render with others rebuilds it.
type BuildKey = (Option<(u32, u32)>, Option<i32>, Backend);

/// A loaded Mitsuba 3 XML scene (`ptlab.load`).
#[pyclass(frozen, name = "Scene", module = "ptlab._ptlab")]
pub struct PyScene {
    pub(super) path: PathBuf,
    /// The `-D` overrides as `name=value`, in keyword order (part of the job's identity).
    pub(super) defines: Vec<String>,
    pub(super) desc: SceneDesc,
    /// The last built scene (BVH included) and the overrides it was built with.
    built: Mutex<Option<(BuildKey, Arc<Scene>)>>,
}

/// Loads a Mitsuba 3 XML scene with `-D name=value` overrides, as `ptlab render -D` does.
/// Errors are `SceneError` carrying the CLI's `file:line: …` message.
#[pyfunction]
#[pyo3(signature = (path, defines=Vec::new()))]
pub fn load(py: Python<'_>, path: PathBuf, defines: Vec<(String, String)>) -> PyResult<PyScene> {
    let desc = py
        .detach(|| scene::load(&path, &defines))
        .map_err(scene_err)?;
    Ok(PyScene {
        defines: defines.iter().map(|(k, v)| format!("{k}={v}")).collect(),
        path,
        desc,
        built: Mutex::new(None),
    })
}

impl PyScene {
    /// The render-ready scene for these overrides, building it (BVH) when the cached one
    /// was made with others.
    pub(super) fn built(
        &self,
        py: Python<'_>,
        res: Option<(u32, u32)>,
        max_depth: Option<i32>,
        accel: Backend,
    ) -> PyResult<Arc<Scene>> {
        let key = (res, max_depth, accel);
        // The lock is never held while the GIL is released (another thread holding the
        // GIL and waiting for it would deadlock with this one waiting for the GIL).
        let lock = || self.built.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((k, s)) = lock().as_ref()
            && *k == key
        {
            return Ok(s.clone());
        }
        let mut desc = self.desc.clone();
        desc.apply_render_overrides(res, max_depth);
        crate::film::check_memory(desc.film.width, desc.film.height).map_err(scene_err)?;
        let s = Arc::new(
            py.detach(|| Scene::build_with(desc, accel))
                .map_err(scene_err)?,
        );
        *lock() = Some((key, s.clone()));
        Ok(s)
    }

    pub(super) fn scene_hash(&self) -> String {
        format!("{:016x}", self.desc.content_hash)
    }
}

#[pymethods]
impl PyScene {
    /// What `ptlab info` prints, as JSON text (the Python wrapper returns a dict).
    fn info_json(&self) -> String {
        let d = &self.desc;
        let inst: Vec<_> = d
            .meshes
            .iter()
            .filter(|m| m.name.starts_with(scene::INSTANCE_PREFIX))
            .collect();
        let mut v = serde_json::json!({
            "scene": self.path.display().to_string(),
            "content_hash": self.scene_hash(),
            "defines": self.defines,
            "film": {"width": d.film.width, "height": d.film.height,
                     "filter": format!("{:?}", d.film.filter)},
            "spp": d.spp,
            "sampler": d.sampler,
            "integrator": {"type": "path", "max_depth": d.integrator.max_depth,
                           "rr_depth": d.integrator.rr_depth,
                           "hide_emitters": d.integrator.hide_emitters},
            "meshes": d.meshes.len(),
            "triangles": d.triangle_count(),
            "spheres": d.spheres.len(),
            "bsdfs": d.bsdfs.len(),
            "emitters": d.emitters.len(),
        });
        if !inst.is_empty() {
            let bytes: usize = inst
                .iter()
                .map(|m| {
                    m.positions.len() * 12
                        + m.normals.len() * 12
                        + m.uvs.len() * 8
                        + m.indices.len() * 12
                })
                .sum();
            v["instanced"] = serde_json::json!({
                "meshes": inst.len(),
                "triangles": inst.iter().map(|m| m.indices.len()).sum::<usize>(),
                "bytes": bytes,
            });
        }
        v.to_string()
    }

    /// The scene file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Film resolution `(width, height)` as loaded.
    #[getter]
    fn resolution(&self) -> (u32, u32) {
        (self.desc.film.width, self.desc.film.height)
    }

    /// The scene's `<sampler sample_count>`: the default spp of `render`.
    #[getter]
    fn spp(&self) -> u32 {
        self.desc.spp
    }

    /// Renders; see `ptlab.Scene.render` in the Python package for the arguments. Returns
    /// `(width, height, rgb bytes, stderr bytes or None, stats JSON or None)`.
    #[pyo3(signature = (spp=None, sampler=None, randomize=None,
        decorrelation=None, dim_map=None, seed=None, scheduler="dynamic-rows".to_string(),
        threads=None, max_depth=None, res=None, accumulate=None, stats=false, stderr=false,
        progress=None, accel=None))]
    #[allow(clippy::too_many_arguments)]
    fn render_raw<'py>(
        &self,
        py: Python<'py>,
        spp: Option<u32>,
        sampler: Option<String>,
        randomize: Option<String>,
        decorrelation: Option<String>,
        dim_map: Option<String>,
        seed: Option<u64>,
        scheduler: String,
        threads: Option<usize>,
        max_depth: Option<i32>,
        res: Option<(u32, u32)>,
        accumulate: Option<PyRef<'py, PyFilm>>,
        stats: bool,
        stderr: bool,
        progress: Option<Py<PyAny>>,
        accel: Option<String>,
    ) -> PyResult<render::RawRender<'py>> {
        let accel = match accel {
            Some(a) => a.parse().map_err(|e: crate::Error| {
                pyo3::exceptions::PyValueError::new_err(e.to_string())
            })?,
            None => Backend::default(),
        };
        let opts = RenderOptions {
            accel,
            spp,
            sampler,
            randomize,
            decorrelation,
            dim_map,
            seed,
            scheduler,
            threads,
            max_depth,
            res,
            stats,
            stderr,
        };
        render::render(py, self, &opts, accumulate.as_deref(), progress)
    }

    fn __repr__(&self) -> String {
        format!(
            "ptlab.Scene({:?}, {}x{}, {} triangles)",
            self.path.display().to_string(),
            self.desc.film.width,
            self.desc.film.height,
            self.desc.triangle_count()
        )
    }
}
