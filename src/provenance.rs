//! Provenance: what every output image and CSV carries, so a number can be traced back to
//! the exact scene, sampler, scheduler, build and machine that produced it.

use serde::{Deserialize, Serialize};

/// The git commit the binary was built from (`-dirty` when the tree had changes).
pub const GIT_COMMIT: &str = env!("PTLAB_GIT_COMMIT");
pub const CRATE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Provenance of one render.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RenderProvenance {
    pub scene: String,
    /// FNV-1a over every file the scene read, as 16 hex digits.
    pub scene_hash: String,
    /// Target samples per pixel.
    pub spp: u32,
    /// Samples per pixel the image actually holds: `spp` for a finished render, fewer for
    /// one stopped by SIGINT/SIGTERM (every pixel then holds samples `0..spp_completed`).
    pub spp_completed: u32,
    pub sampler: String,
    pub scheduler: String,
    pub seed: u64,
    pub threads: usize,
    pub ranks: usize,
    pub width: u32,
    pub height: u32,
    pub max_depth: i32,
    pub wall_s: f64,
    pub git_commit: String,
    pub crate_version: String,
    /// Non-finite samples dropped.
    pub nonfinite: u64,
    /// `Film::hash()` of the accumulators, as 16 hex digits: equal ⇔ bit-identical render.
    pub film_hash: String,
    /// Acceleration backend and SIMD path (`Accel::describe`, e.g. `wide (avx2)`).
    #[serde(default)]
    pub accel: String,
    /// Kernel form of the `path` integrator (`scalar` or `stream`; the image is the same).
    #[serde(default)]
    pub kernel: String,
}

impl RenderProvenance {
    /// As `ptlab.<key>` string attributes (the EXR header form).
    pub fn attributes(&self) -> Vec<(String, String)> {
        let v = serde_json::to_value(self).expect("provenance serialises");
        let mut out = Vec::new();
        if let serde_json::Value::Object(map) = v {
            for (k, v) in map {
                let s = match v {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                out.push((format!("ptlab.{k}"), s));
            }
        }
        out
    }
}

/// The widest vector extension this CPU has, by run-time detection.
fn vector_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512f";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return "avx2";
        }
        "sse2"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH
    }
}

/// Machine facts for experiment provenance: CPU model, logical cores, memory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Machine {
    pub cpu_model: String,
    /// The widest vector instruction set the CPU offers (`avx512f`, `avx2`, `sse2`, or the
    /// architecture): Mitsuba's LLVM variant compiles to it (16 lanes on AVX-512, 8 on
    /// AVX2), so a ratio against it only compares machines of the same width.
    #[serde(default)]
    pub vector_isa: String,
    pub cores: usize,
    pub memory_bytes: u64,
    pub os: String,
}

impl Machine {
    pub fn detect() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let cpu_model = cpuinfo
            .lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|| "unknown".into());
        let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
        let memory_bytes = meminfo
            .lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
            .unwrap_or(0);
        Machine {
            cpu_model,
            vector_isa: vector_isa().to_string(),
            cores: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            memory_bytes,
            os: std::env::consts::OS.to_string(),
        }
    }
}
