//! `Scene.render` and `ptlab.Film`: the offline render of `ptlab render`, run from Python.
//!
//! The job is built from the same library definitions as the CLI's
//! (`SceneDesc::apply_render_overrides`, `sampler::registry::RenderSampler`,
//! `SchedulerArgs::from_spec` + `sched::build`, `kernel::validate_job`) and rendered by the
//! same pass loop (`checkpoint::render_passes`, passes of about a second), so the pixels
//! and `film_hash` equal `ptlab render`'s for the same arguments (pass sizes cannot change
//! the image: every pixel sums its samples in index order).
//!
//! The render runs on a worker thread with the GIL released; the calling thread wakes
//! every 20 ms, takes the GIL briefly and calls `PyErr_CheckSignals` (and the `progress`
//! callback). A pending Ctrl-C sets the job's cancel flag — the schedulers check it before
//! every work unit, so the pass in flight stops within one unit — and the render raises
//! `KeyboardInterrupt` (or whatever the signal handler or callback raised).

use super::convert::rgb_to_bytes;
use super::scene::PyScene;
use super::value_err;
use crate::checkpoint::{JobIdentity, PassPlan, PassReport, render_passes};
use crate::film::Film;
use crate::provenance::{CRATE_VERSION, GIT_COMMIT, RenderProvenance};
use crate::sampler::registry::{self, RenderSampler};
use crate::sched::{self, Progress, RenderJob, SchedulerArgs};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// `(width, height, rgb, stderr, stats JSON)`.
pub type RawRender<'py> = (
    u32,
    u32,
    Bound<'py, PyBytes>,
    Option<Bound<'py, PyBytes>>,
    Option<String>,
);

/// `Scene.render`'s arguments (the `ptlab render` flags of the same names).
pub struct RenderOptions {
    pub spp: Option<u32>,
    /// None: the scene's `<sampler>` (as `ptlab render` without `--sampler`).
    pub sampler: Option<String>,
    pub randomize: Option<String>,
    pub decorrelation: Option<String>,
    pub dim_map: Option<String>,
    pub seed: Option<u64>,
    pub scheduler: String,
    pub threads: Option<usize>,
    pub max_depth: Option<i32>,
    pub res: Option<(u32, u32)>,
    pub stats: bool,
    pub stderr: bool,
    pub accel: crate::accel::Backend,
}

/// What a film accumulated, and of which job.
struct Accumulated {
    identity: JobIdentity,
    film: Film,
    prov: RenderProvenance,
}

/// A film that successive `Scene.render(..., accumulate=film)` calls add samples to: a
/// render to `spp` continues from the samples the film holds, so the image after it is
/// bit-identical to a fresh `spp` render (a convergence curve for the cost of its last
/// point). The renders must describe the same job (scene, `-D`, sampler, seed,
/// resolution, max depth).
#[pyclass(frozen, name = "Film", module = "ptlab._ptlab")]
pub struct PyFilm {
    state: Mutex<Option<Accumulated>>,
}

impl PyFilm {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Accumulated>> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl PyFilm {
    #[new]
    fn new() -> Self {
        PyFilm {
            state: Mutex::new(None),
        }
    }

    /// Samples per pixel the film holds (0 when empty).
    #[getter]
    fn spp(&self) -> u32 {
        self.lock().as_ref().map_or(0, |a| a.prov.spp_completed)
    }

    /// `Film::hash` of the accumulators (16 hex digits; `ptlab.film_hash` in the CLI's
    /// EXR), or None when empty.
    #[getter]
    fn film_hash(&self) -> Option<String> {
        self.lock().as_ref().map(|a| a.prov.film_hash.clone())
    }

    /// `(width, height, rgb bytes)` of the mean, or None when empty.
    fn image_raw<'py>(&self, py: Python<'py>) -> Option<(u32, u32, Bound<'py, PyBytes>)> {
        self.lock().as_ref().map(|a| {
            (
                a.film.width,
                a.film.height,
                rgb_to_bytes(py, &a.film.to_rgb()),
            )
        })
    }

    /// `(width, height, stderr bytes)`, or None when empty.
    fn stderr_raw<'py>(&self, py: Python<'py>) -> Option<(u32, u32, Bound<'py, PyBytes>)> {
        self.lock().as_ref().map(|a| {
            (
                a.film.width,
                a.film.height,
                rgb_to_bytes(py, &a.film.to_stderr_rgb()),
            )
        })
    }

    /// The provenance of the last render into the film (JSON), or None when empty.
    fn provenance_json(&self) -> Option<String> {
        self.lock()
            .as_ref()
            .map(|a| serde_json::to_string(&a.prov).expect("provenance serialises"))
    }

    /// Empties the film.
    fn clear(&self) {
        *self.lock() = None;
    }

    fn __repr__(&self) -> String {
        match self.lock().as_ref() {
            None => "ptlab.Film(empty)".into(),
            Some(a) => format!(
                "ptlab.Film({}x{}, {} spp, {})",
                a.film.width, a.film.height, a.prov.spp_completed, a.prov.sampler
            ),
        }
    }
}

/// Counts the samples the schedulers report.
struct Counter(AtomicU64);

impl Progress for Counter {
    fn advance(&self, samples: u64) {
        self.0.fetch_add(samples, Ordering::Relaxed);
    }
}

/// How often the calling thread looks at signals and calls `progress`.
const POLL: Duration = Duration::from_millis(20);
const PROGRESS_EVERY: Duration = Duration::from_millis(100);

pub fn render<'py>(
    py: Python<'py>,
    scene: &PyScene,
    o: &RenderOptions,
    accumulate: Option<&PyFilm>,
    progress: Option<Py<PyAny>>,
) -> PyResult<RawRender<'py>> {
    if o.scheduler.trim_start().starts_with("mpi-") {
        return Err(PyValueError::new_err(format!(
            "scheduler `{}` runs under mpiexec: use `ptlab render` (the Python module renders \
             in this process with the shared-memory schedulers)",
            o.scheduler
        )));
    }
    let scheduler = sched::build(&SchedulerArgs::from_spec(&o.scheduler).map_err(value_err)?)
        .map_err(value_err)?;
    if let Some((w, h)) = o.res
        && (w == 0 || h == 0 || w > 65536 || h > 65536)
    {
        return Err(PyValueError::new_err(format!(
            "res ({w}, {h}) out of range (1..=65536 per axis)"
        )));
    }
    let dim_map = o
        .dim_map
        .as_deref()
        .map(str::parse)
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("dim_map: {e}")))?;
    let threads = match o.threads {
        Some(0) => return Err(PyValueError::new_err("threads must be at least 1")),
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let spp = o.spp.unwrap_or(scene.desc.spp);
    if spp == 0 {
        return Err(PyValueError::new_err("spp must be at least 1"));
    }
    let built = scene.built(py, o.res, o.max_depth, o.accel)?;
    let (width, height) = (built.camera().width, built.camera().height);
    let choice = RenderSampler {
        sampler: o.sampler.as_deref(),
        seed: o.seed,
        scene_sampler: &scene.desc.sampler,
        scene_params: &scene.desc.sampler_params,
        randomize: o.randomize.as_deref(),
        decorrelation: o.decorrelation.as_deref(),
        dim_map,
    };
    let seed = choice.seed();
    let cfg = choice.config(spp, [width, height]);
    let sampler = registry::build(&cfg).map_err(value_err)?;
    crate::kernel::validate_job(&built, &sampler, spp).map_err(value_err)?;

    let identity = JobIdentity {
        scene_hash: scene.scene_hash(),
        defines: scene.defines.clone(),
        sampler: sampler.describe(),
        seed,
        width,
        height,
        max_depth: built.integrator().max_depth,
        spp,
        crate_version: CRATE_VERSION.into(),
    };
    // The film to continue, and from which sample.
    // Copied out, so that no lock is held while the GIL is released.
    let previous = accumulate.and_then(|f| {
        f.lock()
            .as_ref()
            .map(|a| (a.identity.clone(), a.film.clone(), a.prov.spp_completed))
    });
    let (mut film, start) = match previous {
        Some((prev_identity, prev_film, prev_spp)) => {
            if cfg.pattern_depends_on_spp() {
                return Err(PyValueError::new_err(format!(
                    "accumulate: the points of `{}` depend on the total spp, so a longer \
                     render is not a continuation of a shorter one",
                    identity.sampler
                )));
            }
            let diff = prev_identity.differences(&JobIdentity {
                spp: prev_identity.spp,
                ..identity.clone()
            });
            if !diff.is_empty() {
                return Err(PyValueError::new_err(format!(
                    "accumulate: the film holds another job ({}; `checkpoint` = the film, `this command` = this render)",
                    diff.join("; ")
                )));
            }
            if spp < prev_spp {
                return Err(PyValueError::new_err(format!(
                    "accumulate: the film already holds {prev_spp} spp, more than spp={spp}"
                )));
            }
            (prev_film, prev_spp)
        }
        None => (Film::new(width, height), 0),
    };

    let cancel = AtomicBool::new(false);
    let counter = Counter(AtomicU64::new(0));
    let total = width as u64 * height as u64 * (spp - start) as u64;
    let t = Instant::now();
    let (film_ref, counter_ref, cancel_ref) = (&mut film, &counter, &cancel);
    let (built_ref, sampler_ref, scheduler_ref) = (&*built, &sampler, &scheduler);
    let outcome: PyResult<crate::Result<PassReport>> = py.detach(|| {
        std::thread::scope(|s| {
            let caller = std::thread::current();
            let worker = s.spawn(move || {
                let film = film_ref;
                let job = RenderJob {
                    progress: counter_ref,
                    cancel: Some(cancel_ref),
                    ..RenderJob::new(built_ref, sampler_ref, start..spp, threads)
                };
                let mut plan = PassPlan::new(1.0);
                let r = render_passes(scheduler_ref, &job, film, &mut plan, |_, _| Ok(()));
                caller.unpark();
                r
            });
            let mut failed: Option<PyErr> = None;
            let mut last_progress = Instant::now();
            while !worker.is_finished() {
                std::thread::park_timeout(POLL);
                if failed.is_some() || worker.is_finished() {
                    continue;
                }
                let due = progress.is_some() && last_progress.elapsed() >= PROGRESS_EVERY;
                let r = Python::attach(|py| -> PyResult<()> {
                    py.check_signals()?;
                    if let (true, Some(cb)) = (due, &progress) {
                        cb.call1(py, (counter.0.load(Ordering::Relaxed), total))?;
                    }
                    Ok(())
                });
                if due {
                    last_progress = Instant::now();
                }
                if let Err(e) = r {
                    cancel.store(true, Ordering::SeqCst);
                    failed = Some(e);
                }
            }
            let r = worker
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p));
            match failed {
                Some(e) => Err(e),
                None => Ok(r),
            }
        })
    });
    let report = outcome?.map_err(value_err)?;
    // A Ctrl-C that arrived in the render's last poll interval is raised now.
    py.check_signals()?;
    if let Some(cb) = &progress {
        cb.call1(py, (total, total))?;
    }

    let prov = RenderProvenance {
        scene: scene.path.display().to_string(),
        scene_hash: identity.scene_hash.clone(),
        spp,
        spp_completed: report.spp_completed,
        sampler: if choice.from_scene() {
            format!("{} (the scene's <sampler>)", identity.sampler)
        } else {
            identity.sampler.clone()
        },
        scheduler: report.stats.as_ref().map_or_else(
            || sched::Scheduler::name(&scheduler),
            |s| s.scheduler.clone(),
        ),
        seed,
        threads,
        ranks: 1,
        width,
        height,
        max_depth: identity.max_depth,
        wall_s: t.elapsed().as_secs_f64(),
        git_commit: GIT_COMMIT.into(),
        crate_version: CRATE_VERSION.into(),
        nonfinite: film.dropped(),
        film_hash: format!("{:016x}", film.hash()),
        accel: built.accel().describe(),
        kernel: built.kernel_mode().name().into(),
    };
    let stats_json = if o.stats {
        let mut v = match &report.stats {
            Some(s) => serde_json::json!({
                "format": "ptlab-run-stats/1", "summary": s.summary(), "run": s,
            }),
            None => serde_json::json!({"format": "ptlab-run-stats/1"}),
        };
        v["provenance"] = serde_json::to_value(&prov).expect("provenance serialises");
        Some(v.to_string())
    } else {
        None
    };
    let rgb = rgb_to_bytes(py, &film.to_rgb());
    let se = o.stderr.then(|| rgb_to_bytes(py, &film.to_stderr_rgb()));
    if let Some(f) = accumulate {
        *f.lock() = Some(Accumulated {
            identity,
            film,
            prov,
        });
    }
    Ok((width, height, rgb, se, stats_json))
}
