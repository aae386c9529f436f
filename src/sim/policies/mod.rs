//! One model per real scheduler, with the real scheduler's parameters and unit shapes
//! (`sched/*.rs`, `sched/mpi/*.rs`): [`shared`] for the shared-memory policies (and their
//! distributed analogues), [`mpi`] for the MPI protocols.

pub mod cyclesphi;
pub mod mpi;
pub mod shared;

use super::{Cluster, Costs, Job, Outcome};
use crate::sched::{Assign, TileOrder, TileSize};
use serde::{Deserialize, Serialize};

/// The real schedulers' job shapes and row layouts (`sched::jobs`, built without MPI): a
/// modelled run splits the image into the very jobs and rows a real one renders.
pub use crate::sched::jobs::{JobShape, RowLayout};

/// The master–worker protocols of `sched::mpi::master_worker` that [`mpi`] models
/// (CyclesPhi's is [`Policy::CyclesPhi`], [`cyclesphi`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Protocol {
    /// `blocking-rounds` (named `rounds` before issue #14).
    BlockingRounds,
    Async,
}

/// A modelled scheduler.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    StaticTiles {
        tile: TileSize,
        assign: Assign,
    },
    StaticRows,
    DynamicRows {
        chunk: u32,
    },
    DynamicPixels {
        chunk: u32,
    },
    TileStack {
        tile: TileSize,
        order: TileOrder,
    },
    WorkStealing {
        min_split: u32,
        seed: u64,
    },
    BalancedRows {
        pilot_spp: u32,
    },
    MasterWorker {
        shape: JobShape,
        protocol: Protocol,
        prefetch: bool,
        master_renders: bool,
        /// Pixels per rayon task inside a rank's job (`--task-px`, default 16 as the real
        /// `blocking-rounds`/`async`).
        task_px: u32,
    },
    /// `mpi-static-rows --rows ROWS`: interactive frames gathered as `bytes_per_px`
    /// display pixels (`--frame-format`: f32 12, half4 8, f16 6, u8 3), every rank (the
    /// root included) rendering its rows.
    StaticRowsGather {
        bytes_per_px: u64,
        rows: RowLayout,
    },
    /// CyclesPhi on `nodes` clients plus a master node: offline jobs
    /// (`mpi-master-worker --protocol cyclesphi --job SHAPE`) and interactive frames
    /// (`mpi-static-rows --rows ROWS`, display pixels of the job's
    /// `result_bytes_per_px`), [`cyclesphi`].
    CyclesPhi {
        shape: JobShape,
        rows: RowLayout,
    },
}

impl Policy {
    /// Every policy at the real schedulers' defaults (`sched::registry`, `cli::render`).
    pub fn defaults() -> Vec<Policy> {
        vec![
            Policy::StaticTiles {
                tile: TileSize { w: 32, h: 32 },
                assign: Assign::Block,
            },
            Policy::StaticRows,
            Policy::DynamicRows { chunk: 1 },
            Policy::DynamicPixels { chunk: 1 },
            Policy::TileStack {
                tile: TileSize { w: 32, h: 32 },
                order: TileOrder::Hilbert,
            },
            Policy::WorkStealing {
                min_split: 16,
                seed: 1,
            },
            Policy::BalancedRows { pilot_spp: 1 },
            Policy::MasterWorker {
                shape: JobShape::Rows(4),
                protocol: Protocol::BlockingRounds,
                prefetch: false,
                master_renders: false,
                task_px: crate::sched::guided::RANK_CHUNK_PX,
            },
            Policy::MasterWorker {
                shape: JobShape::Rows(4),
                protocol: Protocol::Async,
                prefetch: false,
                master_renders: false,
                task_px: crate::sched::guided::RANK_CHUNK_PX,
            },
            Policy::StaticRowsGather {
                bytes_per_px: 12,
                rows: RowLayout::Interleaved,
            },
            Policy::CyclesPhi {
                shape: JobShape::Rows(1),
                rows: RowLayout::Interleaved,
            },
        ]
    }

    /// The real scheduler's name with its parameters (as its `--stats` names it).
    pub fn name(&self) -> String {
        match *self {
            Policy::StaticTiles { tile, assign } => {
                format!("static-tiles(tile={tile},assign={assign})")
            }
            Policy::StaticRows => "static-rows".into(),
            Policy::DynamicRows { chunk } => format!("dynamic-rows(chunk={chunk})"),
            Policy::DynamicPixels { chunk } => format!("dynamic-pixels(chunk={chunk})"),
            Policy::TileStack { tile, order } => format!("tile-stack(tile={tile},order={order})"),
            Policy::WorkStealing { min_split, .. } => {
                format!("work-stealing(min-split={min_split})")
            }
            Policy::BalancedRows { pilot_spp } => format!("balanced-rows(pilot-spp={pilot_spp})"),
            Policy::MasterWorker {
                shape,
                protocol,
                prefetch,
                master_renders,
                task_px,
            } => format!(
                "mpi-master-worker({},job={shape}{}{}{})",
                match protocol {
                    Protocol::BlockingRounds => "blocking-rounds",
                    Protocol::Async => "async",
                },
                if task_px != crate::sched::guided::RANK_CHUNK_PX {
                    format!(",task-px={task_px}")
                } else {
                    String::new()
                },
                if prefetch { ",prefetch" } else { "" },
                if master_renders {
                    ",master-renders"
                } else {
                    ""
                }
            ),
            Policy::StaticRowsGather { bytes_per_px, rows } => format!(
                "mpi-static-rows(frame={bytes_per_px}B/px,rows={})",
                rows.name()
            ),
            Policy::CyclesPhi { shape, rows } => {
                format!("cyclesphi(job={shape},rows={})", rows.name())
            }
        }
    }

    /// A short label for tables and plot legends: the defaults' labels are bare
    /// (`mpi-mw-async`), other variants append what differs (`mpi-mw-async-rows1-prefetch`,
    /// `mpi-static-rows-u8`), in the order [`Policy::parse_spec`] reads them.
    pub fn label(&self) -> String {
        match *self {
            Policy::MasterWorker {
                protocol,
                shape,
                prefetch,
                master_renders,
                task_px,
            } => {
                let mut l = match protocol {
                    Protocol::BlockingRounds => "mpi-mw-blocking-rounds".to_string(),
                    Protocol::Async => "mpi-mw-async".to_string(),
                };
                if shape != JobShape::Rows(4) {
                    l += &format!("-{}", shape.to_string().replace(':', ""));
                }
                if task_px != crate::sched::guided::RANK_CHUNK_PX {
                    l += &format!("-task-px{task_px}");
                }
                if prefetch {
                    l += "-prefetch";
                }
                if master_renders {
                    l += "-master-renders";
                }
                l
            }
            Policy::StaticRowsGather { rows, bytes_per_px } => {
                let mut l = "mpi-static-rows".to_string();
                if rows == RowLayout::Contiguous {
                    l += "-contiguous";
                }
                match bytes_per_px {
                    12 => {}
                    8 => l += "-half4",
                    6 => l += "-f16",
                    3 => l += "-u8",
                    b => l += &format!("-{b}B"),
                }
                l
            }
            Policy::CyclesPhi {
                rows: RowLayout::Contiguous,
                ..
            } => "cyclesphi-contiguous".into(),
            Policy::CyclesPhi { .. } => "cyclesphi".into(),
            _ => self.name().split('(').next().unwrap_or("").to_string(),
        }
    }

    /// Whether workers are ranks (one per node, rendering with all its threads).
    pub fn is_mpi(&self) -> bool {
        matches!(
            self,
            Policy::MasterWorker { .. }
                | Policy::StaticRowsGather { .. }
                | Policy::CyclesPhi { .. }
        )
    }

    /// Parses a label (`static-tiles`, `mpi-mw-async`, `cyclesphi`, …) into the policy at
    /// its defaults.
    pub fn by_label(label: &str) -> crate::Result<Policy> {
        let mut all = Policy::defaults();
        all.push(Policy::CyclesPhi {
            shape: JobShape::Rows(1),
            rows: RowLayout::Contiguous,
        });
        all.push(Policy::StaticRowsGather {
            bytes_per_px: 12,
            rows: RowLayout::Contiguous,
        });
        all.iter()
            .find(|p| p.label() == label)
            .copied()
            .ok_or_else(|| {
                crate::Error::Invalid(format!(
                    "unknown scheduler `{label}`; expected one of: {}",
                    all.iter().map(|p| p.label()).collect::<Vec<_>>().join(", ")
                ))
            })
    }
}

impl Policy {
    /// A label ([`Policy::by_label`]) followed by the real schedulers' options that the
    /// model has: `--job rows:N|tile:WxH|guided[:MIN]`, `--task-px N`, `--prefetch`,
    /// `--master-renders`
    /// (`mpi-master-worker`), `--frame-format f32|half4|f16|u8`, `--rows
    /// interleaved|contiguous` (`mpi-static-rows`, the bytes per pixel of `wire.rs`).
    pub fn parse_spec(spec: &str) -> crate::Result<Policy> {
        let mut words = spec.split_whitespace();
        let mut p = Policy::by_label(words.next().unwrap_or(""))?;
        let bad = |w: &str| {
            crate::Error::Invalid(format!(
                "scheduler `{spec}`: option `{w}` does not apply (expected --job, --prefetch, \
                 --master-renders for mpi-mw-*; --frame-format, --rows for mpi-static-rows)"
            ))
        };
        while let Some(w) = words.next() {
            let mut value = || {
                words.next().ok_or_else(|| {
                    crate::Error::Invalid(format!("scheduler `{spec}`: {w} needs a value"))
                })
            };
            match (&mut p, w) {
                (Policy::MasterWorker { shape, .. }, "--job") => {
                    let v = value()?;
                    *shape = v.parse().map_err(|_| bad(v))?;
                }
                (Policy::MasterWorker { task_px, .. }, "--task-px") => {
                    let v = value()?;
                    *task_px = v.parse().ok().filter(|&n| n >= 1).ok_or_else(|| bad(v))?;
                }
                (Policy::MasterWorker { prefetch, .. }, "--prefetch") => *prefetch = true,
                (Policy::MasterWorker { master_renders, .. }, "--master-renders") => {
                    *master_renders = true
                }
                (Policy::StaticRowsGather { bytes_per_px, .. }, "--frame-format") => {
                    let v = value()?;
                    *bytes_per_px = match v {
                        "f32" => 12,
                        "half4" => 8,
                        "f16" => 6,
                        "u8" => 3,
                        _ => return Err(bad(v)),
                    };
                }
                (Policy::StaticRowsGather { rows, .. }, "--rows") => {
                    let v = value()?;
                    *rows = v.parse().map_err(|_| bad(v))?;
                }
                _ => return Err(bad(w)),
            }
        }
        Ok(p)
    }
}

pub(crate) fn run(
    policy: &Policy,
    costs: &Costs,
    job: &Job,
    cluster: &Cluster,
    record: bool,
) -> crate::Result<Outcome> {
    Ok(match *policy {
        Policy::MasterWorker {
            shape,
            protocol,
            prefetch,
            master_renders,
            task_px,
        } => mpi::master_worker(
            costs,
            job,
            cluster,
            mpi::MwOptions {
                shape,
                protocol,
                prefetch,
                master_renders,
                task_px,
            },
            record,
        ),
        Policy::StaticRowsGather { bytes_per_px, rows } => {
            mpi::static_rows_frames(costs, job, cluster, bytes_per_px, rows, record)
        }
        Policy::CyclesPhi { rows, .. } if job.interactive => {
            cyclesphi::interactive(costs, job, cluster, rows, record)
        }
        Policy::CyclesPhi { shape, .. } => cyclesphi::offline(costs, job, cluster, shape, record),
        _ => shared::run(policy, costs, job, cluster, record),
    })
}
