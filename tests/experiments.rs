//! The experiment binaries on tiny configs: CSV columns and row counts, and that an
//! interrupted run (stopped by `PTLAB_EXPERIMENT_MAX_ROWS`, the binaries' testing aid)
//! resumes to exactly the rows of an uninterrupted run — same keys, no duplicates, and
//! identical metric values, since renders are deterministic.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-exp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `bin` with `config` into `out`; returns the exit code.
fn run(bin: &str, config: &Path, out: &Path, max_rows: Option<u32>) -> i32 {
    let mut c = Command::new(bin);
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("--config")
        .arg(config)
        .args(["--profile", "tiny", "--out"])
        .arg(out);
    match max_rows {
        Some(n) => c.env("PTLAB_EXPERIMENT_MAX_ROWS", n.to_string()),
        None => c.env_remove("PTLAB_EXPERIMENT_MAX_ROWS"),
    };
    let o = c.output().expect("binary runs");
    if !o.status.success() && o.status.code() != Some(3) {
        panic!(
            "{bin} failed: {}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
    }
    o.status.code().unwrap_or(-1)
}

type Rows = Vec<BTreeMap<String, String>>;

fn read(path: &Path) -> (Vec<String>, Rows) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| {
            let x = x.unwrap();
            h.iter()
                .cloned()
                .zip(x.iter().map(str::to_string))
                .collect()
        })
        .collect();
    (h, rows)
}

/// (scene, sampler, seed, spp) → (mse, relmse, mse_corrected), asserting unique keys.
fn keyed(rows: &Rows) -> BTreeMap<[String; 4], [String; 3]> {
    let mut m = BTreeMap::new();
    for r in rows {
        let k = [
            r["scene"].clone(),
            r["sampler"].clone(),
            r["seed"].clone(),
            r["spp"].clone(),
        ];
        let v = [
            r["mse"].clone(),
            r["relmse"].clone(),
            r["mse_corrected"].clone(),
        ];
        assert!(m.insert(k.clone(), v).is_none(), "duplicated row {k:?}");
    }
    m
}

/// Uninterrupted run vs a run stopped after `stop_after` rows and resumed (twice: the
/// second resume must find everything complete and add nothing).
fn check_resume(bin: &str, name: &str, toml: &str, csv: &str, expect_rows: usize, stop_after: u32) {
    let dir = tmp_dir(name);
    let config = dir.join("config.toml");
    std::fs::write(&config, toml).unwrap();
    let (full, part) = (dir.join("full"), dir.join("part"));
    assert_eq!(run(bin, &config, &full, None), 0);
    let (header, full_rows) = read(&full.join(csv));
    for col in [
        "scene",
        "sampler",
        "seed",
        "spp",
        "mse",
        "relmse",
        "mse_corrected",
        "wall_s",
    ] {
        assert!(header.iter().any(|h| h == col), "missing column {col}");
    }
    assert_eq!(full_rows.len(), expect_rows);

    assert_eq!(run(bin, &config, &part, Some(stop_after)), 3, "stops early");
    let (_, stopped) = read(&part.join(csv));
    assert_eq!(stopped.len(), stop_after as usize);
    assert_eq!(run(bin, &config, &part, None), 0);
    let (_, resumed) = read(&part.join(csv));
    assert_eq!(resumed.len(), expect_rows);
    assert_eq!(keyed(&resumed), keyed(&full_rows));
    assert_eq!(run(bin, &config, &part, None), 0);
    let (_, again) = read(&part.join(csv));
    assert_eq!(again.len(), expect_rows, "a complete run adds nothing");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn convergence_resumes_to_the_uninterrupted_result() {
    let toml = r#"
[tiny]
scenes = ["cornell-box"]
max_spp = 16
replicates = 2
downsample = 4
threads = 2
[[tiny.samplers]]
name = "independent"
[[tiny.samplers]]
name = "sobol"
randomize = "owen"
[[tiny.samplers]]
name = "ldsampler"
"#;
    // 1 scene × 2 progressive samplers × 2 seeds × 5 levels, plus ldsampler (a fresh render
    // at 1, 4 and 16 spp) × 2 seeds; stop inside the second combo.
    check_resume(
        env!("CARGO_BIN_EXE_convergence"),
        "conv",
        toml,
        "results/convergence/tiny.csv",
        26,
        7,
    );
}

/// Property held: a run killed by SIGKILL at an arbitrary moment (no cleanup, possibly
/// mid-row) resumes to exactly the uninterrupted run's rows — the torn row, if any, and the
/// partial combo are redone, nothing is duplicated or lost.
#[test]
fn convergence_killed_mid_run_resumes_to_the_uninterrupted_result() {
    let toml = r#"
[tiny]
scenes = ["cornell-box"]
max_spp = 64
replicates = 2
downsample = 4
threads = 2
[[tiny.samplers]]
name = "independent"
[[tiny.samplers]]
name = "sobol"
randomize = "owen"
"#;
    let bin = env!("CARGO_BIN_EXE_convergence");
    let dir = tmp_dir("conv-kill");
    let config = dir.join("config.toml");
    std::fs::write(&config, toml).unwrap();
    let (full, part) = (dir.join("full"), dir.join("part"));
    let csv = "results/convergence/tiny.csv";
    assert_eq!(run(bin, &config, &full, None), 0);
    let (_, full_rows) = read(&full.join(csv));
    // 1 scene × 2 samplers × 2 seeds × 7 levels (1 … 64 spp).
    assert_eq!(full_rows.len(), 28);

    let mut child = Command::new(bin)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("--config")
        .arg(&config)
        .args(["--profile", "tiny", "--out"])
        .arg(&part)
        .env_remove("PTLAB_EXPERIMENT_MAX_ROWS")
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("binary starts");
    // Kill once a few rows are on disk, well before the end.
    let path = part.join(csv);
    let t0 = std::time::Instant::now();
    loop {
        let lines = std::fs::read_to_string(&path).map_or(0, |t| t.lines().count());
        if lines > 9 || t0.elapsed().as_secs() > 120 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before it was killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    // Whole lines on disk (header included); a torn last row is not counted.
    let text = std::fs::read_to_string(&path).unwrap();
    let whole = text.matches('\n').count();
    assert!(whole > 1, "killed before any row was written");
    assert!(
        whole - 1 < full_rows.len(),
        "killed run already had every row"
    );
    assert_eq!(run(bin, &config, &part, None), 0);
    let (_, resumed) = read(&path);
    assert_eq!(resumed.len(), full_rows.len());
    assert_eq!(keyed(&resumed), keyed(&full_rows));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn property_a_resumes_to_the_uninterrupted_result() {
    let toml = r#"
[tiny]
max_d_a = 64
max_d_a_prime = 8
scene = "cornell-box"
randomize = "owen"
maps = ["identity", "auto-fail"]
check_dims = 11
max_spp = 8
replicates = 2
downsample = 4
threads = 2
"#;
    // 2 maps × 2 seeds × 4 levels.
    check_resume(
        env!("CARGO_BIN_EXE_property-a"),
        "pa",
        toml,
        "results/property_a/tiny.csv",
        16,
        6,
    );
    // The prefix table: 64 rows for A and 8 for A′, agreeing with the library's check.
    let dir = tmp_dir("pa-prefix");
    let config = dir.join("config.toml");
    std::fs::write(&config, toml).unwrap();
    assert_eq!(
        run(env!("CARGO_BIN_EXE_property-a"), &config, &dir, None),
        0
    );
    let (_, p) = read(&dir.join("results/property_a/tiny_prefixes.csv"));
    assert_eq!(p.len(), 72);
    use ptlab::sampler::sobol::property_a::{Property, analytic_prefixes};
    let mut expect = Vec::new();
    for (prop, n) in [(Property::A, 64), (Property::APrime, 8)] {
        for (i, h) in analytic_prefixes(prop, n).unwrap().into_iter().enumerate() {
            expect.push((
                prop.as_str().to_string(),
                (i + 1).to_string(),
                h.to_string(),
            ));
        }
    }
    let got: Vec<_> = p
        .iter()
        .map(|r| (r["property"].clone(), r["d"].clone(), r["holds"].clone()))
        .collect();
    assert_eq!(got, expect);
    assert!(dir.join("figures/property_a_prefixes.png").is_file());
    assert!(dir.join("figures/property_a_cornell-box.svg").is_file());
    let _ = std::fs::remove_dir_all(dir);
}

/// Runs `bin --profile tiny` with the committed config `config` (repo-relative) into `out`.
fn run_committed(bin: &str, config: &str, out: &Path, max_rows: Option<u32>) -> i32 {
    run(
        bin,
        &Path::new(env!("CARGO_MANIFEST_DIR")).join(config),
        out,
        max_rows,
    )
}

fn keys(rows: &Rows, cols: &[&str]) -> Vec<Vec<String>> {
    let mut k: Vec<Vec<String>> = rows
        .iter()
        .map(|r| cols.iter().map(|c| r[*c].clone()).collect())
        .collect();
    k.sort();
    k
}

fn f(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = `{}`", r[k]))
}

const SCALING_KEY: [&str; 7] = [
    "scene",
    "mode",
    "backend",
    "scheduler",
    "ranks",
    "threads",
    "repeat",
];

/// Properties held: the tiny profile writes one row per (scene, mode, backend, scheduler,
/// ranks, threads, repeat) — MPI rows included when built with MPI; every run of one
/// (scene, mode) has the same film hash (the determinism contract, MPI included); the
/// summary's speedup and efficiency equal T(1)/T(p) and S/p recomputed here from the raw
/// rows (best of repeats); an interrupted run resumes to the same keys and film hashes.
#[test]
fn scaling_tiny_profile_and_resume() {
    let bin = env!("CARGO_BIN_EXE_scaling");
    let cfg = "experiments/configs/scaling.toml";
    let dir = tmp_dir("scaling");
    let (full, part) = (dir.join("full"), dir.join("part"));
    assert_eq!(run_committed(bin, cfg, &full, None), 0);
    let (_, rows) = read(&full.join("results/scaling/tiny.csv"));
    // 1 scene × 2 modes × 2 thread counts × 4 variants × 2 repeats, + MPI: 2 rank counts ×
    // (1 master–worker protocol + static rows).
    let mpi = if cfg!(feature = "mpi") { 4 } else { 0 };
    assert_eq!(rows.len(), 32 + mpi);
    assert_eq!(rows.iter().filter(|r| r["backend"] == "mpi").count(), mpi);
    let k = keys(&rows, &SCALING_KEY);
    let mut dedup = k.clone();
    dedup.dedup();
    assert_eq!(dedup.len(), k.len(), "duplicate keys");
    for mode in ["offline", "interactive"] {
        let hashes: std::collections::BTreeSet<&String> = rows
            .iter()
            .filter(|r| r["mode"] == mode)
            .map(|r| &r["film_hash"])
            .collect();
        assert_eq!(hashes.len(), 1, "{mode}: films differ: {hashes:?}");
    }
    // Speedup / efficiency from the raw rows.
    let mut best: BTreeMap<(String, String, String, String, String), f64> = BTreeMap::new();
    for r in &rows {
        let key = (
            r["mode"].clone(),
            r["backend"].clone(),
            r["scheduler"].clone(),
            r["ranks"].clone(),
            r["threads"].clone(),
        );
        let t = f(r, "time_s");
        let e = best.entry(key).or_insert(t);
        *e = e.min(t);
    }
    let (_, summary) = read(&full.join("results/scaling/tiny_summary.csv"));
    assert_eq!(summary.len(), best.len());
    for s in &summary {
        let k = |ranks: &str, threads: &str| {
            (
                s["mode"].clone(),
                s["backend"].clone(),
                s["scheduler"].clone(),
                ranks.to_string(),
                threads.to_string(),
            )
        };
        let tp = best[&k(&s["ranks"], &s["threads"])];
        let t1 = best[&k("1", "1")];
        let p = f(s, "workers");
        assert!((f(s, "speedup") / (t1 / tp) - 1.0).abs() < 1e-5, "{s:?}");
        assert!(
            (f(s, "efficiency") / (t1 / tp / p) - 1.0).abs() < 1e-5,
            "{s:?}"
        );
    }
    let (_, slopes) = read(&full.join("results/scaling/tiny_slopes.csv"));
    assert!(slopes.iter().all(|r| !r["strong_scaling_slope"].is_empty()));
    for fig in [
        "scaling_speedup_cornell-box_offline",
        "scaling_unit_cornell-box_interactive",
        "scaling_gantt_static-rows",
        "scaling_gantt_dynamic-rows",
        "scaling_gantt_tile-stack",
    ] {
        assert!(full.join(format!("figures/{fig}.png")).is_file(), "{fig}");
        assert!(full.join(format!("figures/{fig}.svg")).is_file(), "{fig}");
    }
    let prov: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(full.join("results/scaling/tiny.json")).unwrap(),
    )
    .unwrap();
    assert!(prov["loadavg_at_start"].is_string());
    assert!(prov["mpi"].is_string());

    assert_eq!(run_committed(bin, cfg, &part, Some(5)), 3, "stops early");
    assert_eq!(read(&part.join("results/scaling/tiny.csv")).1.len(), 5);
    assert_eq!(run_committed(bin, cfg, &part, None), 0);
    let (_, resumed) = read(&part.join("results/scaling/tiny.csv"));
    let with_hash: Vec<&str> = SCALING_KEY.iter().copied().chain(["film_hash"]).collect();
    assert_eq!(keys(&resumed, &with_hash), keys(&rows, &with_hash));
    assert_eq!(run_committed(bin, cfg, &part, None), 0);
    assert_eq!(
        read(&part.join("results/scaling/tiny.csv")).1.len(),
        rows.len(),
        "a complete run adds nothing"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Properties held: one row per recorded frame of every (scheduler, threads) and MPI rank
/// count; the summary's nearest-rank p50/p90 and mean equal those recomputed here from the
/// raw rows; an interrupted run resumes to the same keys.
#[test]
fn interactive_tiny_profile_and_resume() {
    let bin = env!("CARGO_BIN_EXE_interactive");
    let cfg = "experiments/configs/interactive.toml";
    let dir = tmp_dir("interactive");
    let (full, part) = (dir.join("full"), dir.join("part"));
    assert_eq!(run_committed(bin, cfg, &full, None), 0);
    let (_, rows) = read(&full.join("results/interactive/tiny.csv"));
    // 2 thread counts × 2 schedulers × 3 frames, + MPI 2 rank counts × 3 frames.
    let mpi = if cfg!(feature = "mpi") { 6 } else { 0 };
    assert_eq!(rows.len(), 12 + mpi);
    let (_, summary) = read(&full.join("results/interactive/tiny_summary.csv"));
    assert_eq!(summary.len(), (12 + mpi) / 3);
    for s in &summary {
        let mut lat: Vec<f64> = rows
            .iter()
            .filter(|r| {
                ["scene", "backend", "scheduler", "ranks", "threads"]
                    .iter()
                    .all(|c| r[*c] == s[*c])
            })
            .map(|r| f(r, "latency_s") * 1e3)
            .collect();
        lat.sort_by(f64::total_cmp);
        assert_eq!(lat.len(), 3);
        // Nearest rank of 3 values: p50 → 2nd, p90 → 3rd.
        assert!((f(s, "p50_ms") / lat[1] - 1.0).abs() < 1e-5, "{s:?}");
        assert!((f(s, "p90_ms") / lat[2] - 1.0).abs() < 1e-5, "{s:?}");
        let mean = lat.iter().sum::<f64>() / 3.0;
        assert!((f(s, "mean_ms") / mean - 1.0).abs() < 1e-5, "{s:?}");
    }
    assert!(
        full.join("figures/interactive_cornell-box_cdf.png")
            .is_file()
    );
    assert!(
        full.join("figures/interactive_cornell-box_p50.svg")
            .is_file()
    );

    assert_eq!(run_committed(bin, cfg, &part, Some(4)), 3, "stops early");
    assert_eq!(run_committed(bin, cfg, &part, None), 0);
    let (_, resumed) = read(&part.join("results/interactive/tiny.csv"));
    let cols = ["scene", "backend", "scheduler", "ranks", "threads", "frame"];
    assert_eq!(keys(&resumed, &cols), keys(&rows, &cols));
    let _ = std::fs::remove_dir_all(dir);
}

/// Property held: `report` builds REPORT.md from whatever results exist — a section per
/// experiment with results, every linked figure present, the convergence checks stated,
/// experiments without results listed as not run — and marks a non-full run as such.
#[test]
fn report_from_tiny_results() {
    let dir = tmp_dir("report");
    let config = dir.join("convergence.toml");
    std::fs::write(
        &config,
        r#"
[tiny]
scenes = ["cornell-box"]
max_spp = 16
replicates = 2
downsample = 4
threads = 2
[[tiny.samplers]]
name = "independent"
[[tiny.samplers]]
name = "sobol"
randomize = "owen"
"#,
    )
    .unwrap();
    assert_eq!(
        run(env!("CARGO_BIN_EXE_convergence"), &config, &dir, None),
        0
    );
    assert_eq!(
        run_committed(
            env!("CARGO_BIN_EXE_scaling"),
            "experiments/configs/scaling.toml",
            &dir,
            None
        ),
        0
    );
    let o = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    assert!(md.contains("## Convergence"));
    assert!(md.contains("## Scaling"));
    assert!(!md.contains("## Interactive"));
    assert!(md.contains("Not run (no results): property_a, interactive, simulate, peers, rays."));
    // The summary names each section's profile and links it; every comparison carries an
    // interval.
    assert!(md.contains("## Summary"));
    assert!(md.contains("(profile `tiny`: CI-sized, indicative only)"));
    assert!(md.contains("*Profile:* **`tiny`**"));
    assert!(md.contains("independent sampling's slope"));
    assert!(md.contains("MSE ÷ independent [95 % CI]"));
    assert!(md.contains("lowest error `sobol-owen`"));
    assert!(md.contains("offline E("));
    let mut links = 0;
    for part in md.split("](").skip(1) {
        let link = &part[..part.find(')').unwrap()];
        if let Some(anchor) = link.strip_prefix('#') {
            assert!(
                md.contains(&format!("<a id=\"{anchor}\">")),
                "broken anchor {link}"
            );
            continue;
        }
        assert!(dir.join(link).is_file(), "broken figure link {link}");
        links += 1;
    }
    assert!(links >= 6, "{links} figure links");
    let _ = std::fs::remove_dir_all(dir);
}
