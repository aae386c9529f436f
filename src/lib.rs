//! ptlab — a research test bed for sampling and scheduling in Monte Carlo path tracing.
//!
//! One path-tracing kernel ([`kernel`]), pluggable samplers ([`sampler`]) and pluggable
//! schedulers ([`sched`]). Determinism is the contract between them: a sample's numbers
//! depend only on `(pixel, sample index, dimension, seed)`, and every pixel sums its samples
//! in index order, so the same job gives a bit-identical image under every scheduler and
//! thread count. See `docs/ARCHITECTURE.md`.

pub mod accel;
pub mod bsdf;
pub mod checkpoint;
pub mod emitter;
pub mod error;
pub mod film;
pub mod kernel;
pub mod math;
pub mod metrics;
pub mod plot;
pub mod provenance;
#[cfg(feature = "python")]
mod python;
pub mod resources;
pub mod sampler;
pub mod scene;
pub mod sched;
pub mod sim;
pub mod texture;
pub mod warp;

pub use error::{Error, Result};
