//! The discrete-event simulator (`ptlab::sim`): closed forms it must reproduce exactly,
//! determinism, and its validation against this machine's committed measurements.

use ptlab::film::Rect;
use ptlab::sched::{Assign, TileOrder, TileSize};
use ptlab::sim::validation::{self, max_errors};
use ptlab::sim::{
    Cluster, CostMap, Costs, Job, JobShape, LocalCosts, Network, Policy, Protocol, RowLayout,
};
use std::path::Path;

/// A cluster with free local operations (claims, steals, pass starts, packing), so closed
/// forms hold exactly.
fn ideal(nodes: usize, threads: usize, network: Network) -> Cluster {
    Cluster {
        nodes,
        threads,
        cores_per_host: threads as f64,
        ranks_per_host: 1,
        process_cores: threads as f64,
        background: 0.0,
        network,
        local: LocalCosts {
            claim_ns: 0.0,
            steal_ns: 0.0,
            pass_start_ns: 0.0,
            job_ns: 0.0,
            encode_ns_per_px: 0.0,
            decode_ns_per_px: 0.0,
        },
    }
}

fn free_network() -> Network {
    Network {
        latency_s: 0.0,
        link_bw: f64::INFINITY,
        root_bw: f64::INFINITY,
        overhead_s: 0.0,
        eager_limit: u64::MAX,
    }
}

fn uniform(w: u32, h: u32, ns: f64) -> Costs {
    Costs::new(CostMap::uniform(w, h, 1, ns).unwrap(), w, h, 1.0).unwrap()
}

/// Static rows on a uniform map whose height divides by the workers is an exact division:
/// wall = total / workers, every worker equally busy.
#[test]
fn static_rows_uniform_is_exact_division() {
    let costs = uniform(64, 48, 1000.0);
    for threads in [1, 2, 3, 4, 6, 8] {
        let c = ideal(1, threads, free_network());
        let o =
            ptlab::sim::simulate(&Policy::StaticRows, &costs, &Job::offline(10), &c, true).unwrap();
        let expect = 64.0 * 48.0 * 1000.0 * 10.0 / threads as f64;
        assert!(
            (o.wall_ns - expect).abs() < 1e-6 * expect,
            "{threads}: {}",
            o.wall_ns
        );
        assert!((o.imbalance() - 1.0).abs() < 1e-12);
        assert_eq!(o.units.len(), 48);
    }
}

/// Every shared-memory policy on a uniform map with free operations renders all the work
/// exactly once (Σ busy = total cost) and no faster than total / workers; the dynamic ones
/// with many equal units reach that bound within one unit.
#[test]
fn every_shared_policy_conserves_work() {
    let costs = uniform(96, 64, 500.0);
    let total = 96.0 * 64.0 * 500.0 * 4.0;
    let policies = [
        Policy::StaticTiles {
            tile: TileSize { w: 16, h: 16 },
            assign: Assign::Cyclic,
        },
        Policy::StaticRows,
        Policy::DynamicRows { chunk: 2 },
        Policy::DynamicPixels { chunk: 16 },
        Policy::TileStack {
            tile: TileSize { w: 16, h: 16 },
            order: TileOrder::Hilbert,
        },
        Policy::WorkStealing {
            min_split: 8,
            seed: 3,
        },
        Policy::BalancedRows { pilot_spp: 1 },
    ];
    for p in policies {
        let c = ideal(1, 4, free_network());
        let o = ptlab::sim::simulate(&p, &costs, &Job::offline(4), &c, true).unwrap();
        let busy: f64 = o.busy_ns.iter().sum();
        assert!(
            (busy - total).abs() < 1e-6 * total,
            "{}: busy {busy}",
            p.name()
        );
        let samples: u64 = o.units.iter().map(|u| u.samples).sum();
        assert_eq!(samples, 96 * 64 * 4, "{}", p.name());
        assert!(o.wall_ns >= total / 4.0 * (1.0 - 1e-9), "{}", p.name());
        if matches!(p, Policy::DynamicPixels { .. } | Policy::DynamicRows { .. }) {
            let unit = 16.0
                * 500.0
                * 4.0
                * if matches!(p, Policy::DynamicRows { .. }) {
                    12.0
                } else {
                    1.0
                };
            assert!(
                o.wall_ns <= total / 4.0 + unit + 1e-6,
                "{}: {}",
                p.name(),
                o.wall_ns
            );
        }
    }
}

/// Balanced rows cuts a map whose top half costs 3× its bottom half into equal-cost bands
/// (2 workers: rows 0..20 and 20..60), where static rows gives one worker 3/4 of the work.
#[test]
fn balanced_rows_equalises_a_skewed_map() {
    let (w, h) = (8u32, 60u32);
    let cost: Vec<f64> = (0..w * h)
        .map(|i| if i / w < h / 2 { 3.0 } else { 1.0 })
        .collect();
    let costs = Costs::new(CostMap::from_pixels(w, h, 1, &cost).unwrap(), w, h, 1.0).unwrap();
    let c = ideal(1, 2, free_network());
    let stat =
        ptlab::sim::simulate(&Policy::StaticRows, &costs, &Job::offline(1), &c, false).unwrap();
    let bal = ptlab::sim::simulate(
        &Policy::BalancedRows { pilot_spp: 1 },
        &costs,
        &Job::offline(1),
        &c,
        false,
    )
    .unwrap();
    let total: f64 = cost.iter().sum();
    // Static: the top band holds the expensive half → 3/4 of the work.
    assert!((stat.wall_ns - 0.75 * total).abs() < 1e-9);
    assert!((stat.imbalance() - 1.5).abs() < 1e-9);
    // Balanced: rows 0..20 (20·24 = 480) vs 20..60 (10·24 + 30·8 = 480).
    assert!(
        (bal.busy_ns[0] - total / 2.0).abs() < 1e-9,
        "{:?}",
        bal.busy_ns
    );
}

/// Master saturation: when the root needs longer to take a result than a worker needs to
/// render one, async master–worker is bound by the root (wall ≈ jobs × service) and adding
/// workers does not help.
#[test]
fn async_master_saturates_when_messages_outweigh_rendering() {
    let costs = uniform(100, 100, 1.0); // 1 ns per pixel-sample: rendering is nearly free
    let slow_root = Network {
        latency_s: 0.0,
        link_bw: f64::INFINITY,
        root_bw: 1e8, // 100 MB/s: a 1-row job (100 px · 64 B + header) takes 64.6 µs
        overhead_s: 0.0,
        eager_limit: u64::MAX,
    };
    let p = Policy::MasterWorker {
        shape: JobShape::Rows(1),
        protocol: Protocol::Async,
        prefetch: true,
        master_renders: false,
        task_px: 16,
    };
    let service = (7.0 + 8.0 * 100.0) * 8.0 / 1e8 * 1e9;
    let mut walls = Vec::new();
    for nodes in [3, 9, 33] {
        let o = ptlab::sim::simulate(
            &p,
            &costs,
            &Job::offline(1),
            &ideal(nodes, 1, slow_root),
            false,
        )
        .unwrap();
        assert!(
            (o.wall_ns - 100.0 * service).abs() < 0.02 * 100.0 * service,
            "{nodes}: {}",
            o.wall_ns
        );
        assert!(
            o.master_utilisation() > 0.97,
            "{nodes}: {}",
            o.master_utilisation()
        );
        walls.push(o.wall_ns);
    }
    assert!((walls[2] / walls[0] - 1.0).abs() < 0.02, "{walls:?}");
}

/// Rounds: a round lasts as long as its slowest job. Jobs of two costs alternating over
/// two workers: every round pairs a slow and a fast job → wall = rounds × slow job.
#[test]
fn rounds_wait_for_the_slowest_job() {
    let (w, h) = (10u32, 8u32);
    let cost: Vec<f64> = (0..w * h)
        .map(|i| if (i / w) % 2 == 0 { 10.0 } else { 1.0 })
        .collect();
    let costs = Costs::new(CostMap::from_pixels(w, h, 1, &cost).unwrap(), w, h, 1.0).unwrap();
    let p = Policy::MasterWorker {
        shape: JobShape::Rows(1),
        protocol: Protocol::BlockingRounds,
        prefetch: false,
        master_renders: false,
        task_px: 16,
    };
    let o = ptlab::sim::simulate(
        &p,
        &costs,
        &Job::offline(1),
        &ideal(3, 1, free_network()),
        false,
    )
    .unwrap();
    assert!((o.wall_ns - 4.0 * 100.0).abs() < 1e-9, "{}", o.wall_ns);
}

/// `mpi-static-rows --rows interleaved` (the real default) is modelled as such: on a map
/// whose top half costs 3× the bottom half, 4 ranks with interleaved rows each get the same
/// work (frame = total / 4), while contiguous bands leave the top bands' ranks the slowest
/// (frame = 3 · 10 rows of the cheap cost = 1.5 × total / 4).
#[test]
fn static_rows_gather_models_interleaved_rows() {
    let (w, h) = (10u32, 40u32);
    let cost: Vec<f64> = (0..w * h)
        .map(|i| if i / w < h / 2 { 30.0 } else { 10.0 })
        .collect();
    let costs = Costs::new(CostMap::from_pixels(w, h, 1, &cost).unwrap(), w, h, 1.0).unwrap();
    let total: f64 = cost.iter().sum();
    let frame = |rows| {
        ptlab::sim::simulate(
            &Policy::StaticRowsGather {
                bytes_per_px: 12,
                rows,
            },
            &costs,
            &Job::frame(12),
            &ideal(4, 1, free_network()),
            false,
        )
        .unwrap()
        .frame_ns
    };
    let (inter, contig) = (frame(RowLayout::Interleaved), frame(RowLayout::Contiguous));
    assert!((inter - total / 4.0).abs() < 1e-6, "interleaved {inter}");
    assert!(
        (contig - 1.5 * total / 4.0).abs() < 1e-6,
        "contiguous {contig}"
    );
}

/// Interactive static rows: frame = slowest band + gather of the display bytes through the
/// root's adapter (α = 0).
#[test]
fn static_rows_frame_is_band_plus_gather() {
    let costs = uniform(100, 40, 10.0);
    let net = Network {
        root_bw: 1e9,
        ..free_network()
    };
    let o = ptlab::sim::simulate(
        &Policy::StaticRowsGather {
            bytes_per_px: 12,
            rows: RowLayout::Contiguous,
        },
        &costs,
        &Job::frame(12),
        &ideal(4, 1, net),
        false,
    )
    .unwrap();
    let band = 10.0 * 100.0 * 10.0; // 10 rows of 100 px at 10 ns
    let gather = 3.0 * 1000.0 * 12.0 / 1e9 * 1e9; // three remote bands
    assert!(
        (o.frame_ns - (band + gather)).abs() < 1e-6,
        "{}",
        o.frame_ns
    );
}

/// Same inputs ⇒ the same outcome, bit for bit (seeded stealing, ordered events).
#[test]
fn simulation_is_deterministic() {
    let costs = uniform(128, 72, 123.0);
    let c = Cluster::salomon(16);
    for p in Policy::defaults() {
        let a = ptlab::sim::simulate(&p, &costs, &Job::offline(8), &c, true).unwrap();
        let b = ptlab::sim::simulate(&p, &costs, &Job::offline(8), &c, true).unwrap();
        assert_eq!(a.wall_ns.to_bits(), b.wall_ns.to_bits(), "{}", p.name());
        let json = |o: &ptlab::sim::Outcome| serde_json::to_string(&o.units).unwrap();
        assert_eq!(json(&a), json(&b), "{}", p.name());
    }
}

/// Bad input is a clear error, not a panic.
#[test]
fn bad_inputs_are_errors() {
    assert!(CostMap::from_pixels(2, 2, 1, &[1.0, 2.0, 3.0]).is_err());
    assert!(CostMap::from_pixels(1, 1, 1, &[f64::NAN]).is_err());
    assert!(Costs::new(CostMap::uniform(2, 2, 1, 1.0).unwrap(), 4, 4, 0.0).is_err());
    let costs = uniform(4, 4, 1.0);
    let mut c = Cluster::salomon(1);
    c.nodes = 0;
    assert!(
        ptlab::sim::simulate(&Policy::StaticRows, &costs, &Job::offline(1), &c, false).is_err()
    );
    assert!(Policy::by_label("no-such").is_err());
    // A trace unit outside the image is an error naming the unit.
    let unit = ptlab::sched::UnitRecord {
        rect: Rect::new(0, 0, 5, 1),
        worker: 0,
        start_ns: 0,
        end_ns: 10,
        samples: 5,
        pixels: None,
    };
    let e = CostMap::from_units(4, 4, 1, &[unit])
        .unwrap_err()
        .to_string();
    assert!(e.contains("unit 0"), "{e}");
}

/// The validation on the committed traces of `scripts/sim-validate` (large-mesh 96², 32
/// spp, this 2-core machine under other jobs' load; `reports/results/simulate/validation`).
/// Stated bounds — what the simulator is trusted to on a shared, noisy machine (the
/// committed traces give 11 % / 17 % speed-matched, 28 % / 61 % blind, 0.07 imbalance):
/// * speed-matched (each run's own rendering speed; tests the scheduling model):
///   shared-memory wall within 15 %, MPI within 25 %;
/// * blind (one calibrated core share for every run; adds the load noise — a 1-rank
///   interactive frame rendered at 0.6× the reference's speed a minute later): shared-memory
///   within 35 %, MPI within 70 %;
/// * imbalance (max/mean busy) within 0.1 of the measured value.
#[test]
fn validation_errors_are_within_the_stated_bounds() {
    let dir =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/results/simulate/validation/traces");
    let (cal, rows) = validation::validate(&dir).unwrap();
    assert!(cal.cores > 0.5 && cal.cores <= 2.0, "{cal:?}");
    assert_eq!(
        rows.len(),
        24,
        "every measured run but the reference and the calibration"
    );
    let e = max_errors(&rows);
    let (s, m) = (e["shared"], e["mpi"]);
    assert!(s.matched <= 0.15, "shared speed-matched {s:?}");
    assert!(m.matched <= 0.25, "mpi speed-matched {m:?}");
    assert!(s.blind <= 0.35, "shared blind {s:?}");
    assert!(m.blind <= 0.70, "mpi blind {m:?}");
    assert!(s.imbalance <= 0.1 && m.imbalance <= 0.1, "{s:?} {m:?}");
}

#[path = "../experiments/report/simulate.rs"]
mod report_simulate;

/// The report section renders the committed results (scaling table, below-90 % table,
/// validation errors, figure links relative to `reports/`) and is `None` without results.
#[test]
fn report_section_renders_committed_results() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/results");
    let md = report_simulate::section(&results)
        .unwrap()
        .expect("committed quick results");
    // The medium profile's results when committed, else full's, else quick's.
    let profile = ["medium", "full", "quick"]
        .into_iter()
        .find(|p| results.join(format!("simulate/{p}_scaling.csv")).exists())
        .unwrap();
    assert!(
        md.contains(&format!("](figures/simulate_{profile}_offline.svg)")),
        "{md}"
    );
    assert!(md.contains("| mpi-mw-blocking-rounds |"), "{md}");
    assert!(md.contains("first < 90 %"), "{md}");
    assert!(md.contains("Validation on this machine"), "{md}");
    let empty = std::env::temp_dir().join(format!("ptlab-sim-report-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    assert!(report_simulate::section(&empty).unwrap().is_none());
    std::fs::remove_dir_all(&empty).unwrap();
}

/// The committed large-mesh cost map (a 1-thread `dynamic-pixels --chunk 16` trace at
/// 192×108) that every Salomon prediction is built on.
fn large_mesh_map() -> CostMap {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reports/results/simulate/large-mesh-192x108.json");
    let m = ptlab::sim::measured::Measured::load(&path).unwrap();
    CostMap::from_units(m.width, m.height, m.spp, &m.units).unwrap()
}

/// Property (issue #14): the simulator's CyclesPhi, with one calibrated per-node speed per
/// mode and nothing else fitted, reproduces the slides' strong-scaling tables — simulated
/// time within ±12 % of the slides' at every node count 1–64, offline (1024 spp) and
/// interactive (1 spp, half4 frames, interleaved rows) — and the 64-node interactive
/// efficiency T(1)/(64·T(64)) within ±5 points of the slides' 83.7 %. The contiguous
/// reading of "one row to one node" cannot: its 64-node interactive time is off by more.
#[test]
fn cyclesphi_reproduces_the_slides_tables() {
    use ptlab::sim::slides;
    let map = large_mesh_map();
    let interleaved = Policy::by_label("cyclesphi").unwrap();
    for interactive in [false, true] {
        let fit = slides::fit(&interleaved, &map, interactive).unwrap();
        for (i, e) in fit.errors().iter().enumerate() {
            assert!(
                e.abs() <= 0.12,
                "interactive={interactive}: {} nodes off by {:.1} %: {fit:?}",
                slides::NODES[i],
                100.0 * e
            );
        }
        if interactive {
            let eff = fit.simulated_efficiency()[6];
            assert!((eff - 0.837).abs() <= 0.05, "64-node efficiency {eff}");
        }
    }
    let contiguous = Policy::by_label("cyclesphi-contiguous").unwrap();
    let fit = slides::fit(&contiguous, &map, true).unwrap();
    assert!(fit.max_abs_error() > 0.12, "{fit:?}");
}

/// Property (issue #14 item 6): on the slides' benchmark at 64 Salomon rendering nodes,
/// `async --job guided` (one-row jobs, then partial rows down to 24 × 16 px) leaves the
/// ranks less idle after their last job than `async --job rows:1` and so has the higher
/// efficiency T(1)/(64·T(64)); its list is made for the 64 workers (more jobs than rows,
/// none below MIN) and with one worker it is `rows:1`'s.
#[test]
fn guided_jobs_shorten_the_offline_tail() {
    let map = large_mesh_map();
    let costs = Costs::new(map, 1920, 1080, 1.0).unwrap();
    let job = ptlab::sim::slides::job(false);
    let run = |spec: &str, ranks: usize| {
        let p = Policy::parse_spec(spec).unwrap();
        ptlab::sim::simulate(&p, &costs, &job, &Cluster::salomon(ranks), true).unwrap()
    };
    let mut eff = Vec::new();
    let mut tail = Vec::new();
    for spec in ["mpi-mw-async --job rows:1", "mpi-mw-async --job guided"] {
        let t1 = run(spec, 2);
        assert_eq!(
            t1.work_units, 1080,
            "{spec}: one worker renders one-row jobs"
        );
        let o = run(spec, 65);
        let mut last = vec![0f64; 65];
        for u in &o.units {
            last[u.worker as usize] = last[u.worker as usize].max(u.end_ns as f64);
            assert!(
                u.rect.area() >= 384 || u.rect.width() == 1920,
                "{spec}: {:?}",
                u.rect
            );
        }
        tail.push(last[1..].iter().map(|l| o.wall_ns - l).sum::<f64>() / (64.0 * o.wall_ns));
        eff.push(t1.wall_ns / (64.0 * o.wall_ns));
        if spec.ends_with("guided") {
            assert!(o.work_units > 1080, "{} jobs", o.work_units);
        }
    }
    assert!(tail[1] < 0.5 * tail[0], "end idle: rows:1 {tail:?} guided");
    assert!(eff[1] > eff[0], "efficiency rows:1, guided: {eff:?}");
}
