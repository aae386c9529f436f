//! Scene broadcast: rank 0 loads and serialises the scene description once; every rank
//! rebuilds the same render-ready `Scene` from it (the BVH build is deterministic), so
//! workers need no access to scene files — the slides' Bcast of KernelData/KernelTextures.

use super::Mpi;
use crate::scene::SceneDesc;
use mpi::traits::*;
use std::time::Instant;

/// Bytes and time of the broadcast (as seen by this rank).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BroadcastStats {
    pub bytes: u64,
    pub seconds: f64,
}

/// Broadcasts rank 0's `load()` result. A load failure on rank 0 is broadcast too, so every
/// rank returns `Err` with rank 0's message instead of waiting forever.
pub fn scene(
    mpi: &Mpi,
    load: impl FnOnce() -> crate::Result<SceneDesc>,
) -> (Result<SceneDesc, String>, BroadcastStats) {
    let root = mpi.world.process_at_rank(0);
    let t = Instant::now();
    let mut payload: Vec<u8> = Vec::new();
    if mpi.rank == 0 {
        match load().map_err(|e| e.to_string()).and_then(|d| {
            postcard::to_allocvec(&d).map_err(|e| format!("cannot serialise the scene: {e}"))
        }) {
            Ok(bytes) => {
                payload.push(1);
                payload.extend_from_slice(&bytes);
            }
            Err(msg) => {
                payload.push(0);
                payload.extend_from_slice(msg.as_bytes());
            }
        }
    }
    let mut len = payload.len() as u64;
    root.broadcast_into(&mut len);
    payload.resize(len as usize, 0);
    root.broadcast_into(&mut payload[..]);
    let stats = BroadcastStats {
        bytes: len,
        seconds: t.elapsed().as_secs_f64(),
    };
    let result = match payload.first() {
        Some(1) => postcard::from_bytes::<SceneDesc>(&payload[1..])
            .map_err(|e| format!("rank {}: cannot decode the broadcast scene: {e}", mpi.rank)),
        _ => Err(format!(
            "rank 0: {}",
            String::from_utf8_lossy(payload.get(1..).unwrap_or(&[]))
        )),
    };
    (result, stats)
}
