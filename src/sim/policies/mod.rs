//! One model per real scheduler, with the real scheduler's parameters and unit shapes
//! (`sched/*.rs`, `sched/mpi/*.rs`): [`shared`] for the shared-memory policies (and their
//! distributed analogues), [`mpi`] for the MPI protocols.

pub mod mpi;
pub mod shared;

use super::{Cluster, Costs, Job, Outcome};
use crate::sched::{Assign, TileOrder, TileSize};
use serde::{Deserialize, Serialize};

/// `--job rows:N | tile:WxH` of `mpi-master-worker` (`sched::mpi::jobs`, which is only
/// built with the `mpi` feature; the simulator needs no MPI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum JobShape {
    Rows(u32),
    Tile(u32, u32),
}

impl JobShape {
    /// The jobs of a `width × height` image in scanline order (as `sched::mpi::jobs::split`).
    pub fn split(self, width: u32, height: u32) -> Vec<crate::film::Rect> {
        let (tw, th) = match self {
            JobShape::Rows(n) => (width, n.max(1)),
            JobShape::Tile(w, h) => (w.max(1), h.max(1)),
        };
        let mut out = Vec::new();
        for y in (0..height).step_by(th as usize) {
            for x in (0..width).step_by(tw as usize) {
                out.push(crate::film::Rect::new(
                    x,
                    y,
                    (x + tw).min(width),
                    (y + th).min(height),
                ));
            }
        }
        out
    }
}

impl std::fmt::Display for JobShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobShape::Rows(n) => write!(f, "rows:{n}"),
            JobShape::Tile(w, h) => write!(f, "tile:{w}x{h}"),
        }
    }
}

/// The master–worker protocols of `sched::mpi::master_worker`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Protocol {
    Rounds,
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
    },
    /// `mpi-static-rows`: interactive frames gathered as `bytes_per_px` display pixels.
    StaticRowsGather {
        bytes_per_px: u64,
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
                protocol: Protocol::Rounds,
                prefetch: false,
                master_renders: false,
            },
            Policy::MasterWorker {
                shape: JobShape::Rows(4),
                protocol: Protocol::Async,
                prefetch: false,
                master_renders: false,
            },
            Policy::StaticRowsGather { bytes_per_px: 12 },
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
            } => format!(
                "mpi-master-worker({},job={shape}{}{})",
                match protocol {
                    Protocol::Rounds => "rounds",
                    Protocol::Async => "async",
                },
                if prefetch { ",prefetch" } else { "" },
                if master_renders {
                    ",master-renders"
                } else {
                    ""
                }
            ),
            Policy::StaticRowsGather { bytes_per_px } => {
                format!("mpi-static-rows(frame={bytes_per_px}B/px)")
            }
        }
    }

    /// A short label for tables and plot legends.
    pub fn label(&self) -> String {
        match *self {
            Policy::MasterWorker { protocol, .. } => match protocol {
                Protocol::Rounds => "mpi-mw-rounds".into(),
                Protocol::Async => "mpi-mw-async".into(),
            },
            Policy::StaticRowsGather { .. } => "mpi-static-rows".into(),
            _ => self.name().split('(').next().unwrap_or("").to_string(),
        }
    }

    /// Whether workers are ranks (one per node, rendering with all its threads).
    pub fn is_mpi(&self) -> bool {
        matches!(
            self,
            Policy::MasterWorker { .. } | Policy::StaticRowsGather { .. }
        )
    }

    /// Parses a label (`static-tiles`, `mpi-mw-rounds`, …) into the policy at its defaults.
    pub fn by_label(label: &str) -> crate::Result<Policy> {
        let all = Policy::defaults();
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
        } => mpi::master_worker(
            costs,
            job,
            cluster,
            mpi::MwOptions {
                shape,
                protocol,
                prefetch,
                master_renders,
            },
            record,
        ),
        Policy::StaticRowsGather { bytes_per_px } => {
            mpi::static_rows_frames(costs, job, cluster, bytes_per_px, record)
        }
        _ => shared::run(policy, costs, job, cluster, record),
    })
}
