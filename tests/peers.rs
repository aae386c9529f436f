//! The `peers` harness on its tiny profile: one CSV row per (scene, run, renderer), ptlab's
//! rows measured (samples = width·height·spp, positive CPU time, peak RSS), Mitsuba's rows
//! either measured or skipped with a recorded reason, ratios formed from the paired rows,
//! and the report section carrying the table. A second run with a Python that does not
//! exist must still succeed, with every Mitsuba row skipped and the reason recorded.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

type Rows = Vec<BTreeMap<String, String>>;

fn read(path: &Path) -> Rows {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let h: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|x| {
            let x = x.unwrap();
            h.iter()
                .cloned()
                .zip(x.iter().map(str::to_string))
                .collect()
        })
        .collect()
}

fn run(out: &Path, python: Option<&str>) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_peers"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["--profile", "tiny", "--out"])
        .arg(out);
    match python {
        Some(p) => c.env("PTLAB_PEERS_PYTHON", p),
        None => c.env_remove("PTLAB_PEERS_PYTHON"),
    };
    let o = c.output().expect("peers runs");
    assert!(
        o.status.success(),
        "peers failed: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-peers-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn f(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or(f64::NAN)
}

fn check(out: &Path, stdout: &str, expect_mitsuba: Option<bool>) {
    let res = out.join("results/peers");
    let rows = read(&res.join("tiny.csv"));
    // tiny: 1 scene × 2 runs × (ptlab, ptlab with `--accel cwbvh`, ptlab with `--kernel
    // scalar`, scalar_rgb), alternating within a run.
    let order: Vec<(String, String)> = rows
        .iter()
        .map(|r| (r["run"].clone(), r["renderer"].clone()))
        .collect();
    let want: Vec<(String, String)> = ["0", "1"]
        .iter()
        .flat_map(|run| {
            ["ptlab", "ptlab-cwbvh", "ptlab-scalar", "mitsuba-scalar_rgb"]
                .map(|r| (run.to_string(), r.to_string()))
        })
        .collect();
    assert_eq!(order, want);
    for r in &rows {
        if r["renderer"].starts_with("ptlab") {
            assert_eq!(r["status"], "ok", "{r:?}");
            // The kernel form each ran, from its provenance: the default is the stream.
            let kernel = if r["renderer"] == "ptlab-scalar" {
                "scalar"
            } else {
                "stream"
            };
            assert_eq!(r["kernel"], kernel, "{r:?}");
            assert_eq!(r["samples"], (16 * 16 * 2).to_string());
            assert!(
                f(r, "render_cpu_s") > 0.0 && f(r, "render_wall_s") > 0.0,
                "{r:?}"
            );
            assert!(f(r, "peak_rss_mib") > 1.0, "{r:?}");
            let sps = f(r, "samples") / f(r, "render_cpu_s");
            assert!(
                (f(r, "samples_per_cpu_s") / sps - 1.0).abs() < 1e-5,
                "{r:?}"
            );
        } else {
            match r["status"].as_str() {
                "ok" => assert_eq!(r["samples"], (16 * 16 * 2).to_string(), "{r:?}"),
                "skipped" => assert!(!r["reason"].is_empty(), "skip without a reason: {r:?}"),
                s => panic!("status {s}"),
            }
            if let Some(m) = expect_mitsuba {
                assert_eq!(r["status"] == "ok", m, "{r:?}");
            }
        }
    }
    // Ratios: ptlab over the peer within each run, min ≤ median ≤ max; rows for the default
    // backend, `ptlab-cwbvh` and `ptlab-scalar` against scalar_rgb, and the two variants
    // against `ptlab`.
    let ratios = read(&res.join("tiny_ratios.csv"));
    let cpu: Vec<_> = ratios
        .iter()
        .filter(|r| r["metric"] == "samples_per_cpu_s")
        .collect();
    let pairs: Vec<(&str, &str)> = cpu
        .iter()
        .map(|r| (r["ours"].as_str(), r["peer"].as_str()))
        .collect();
    assert_eq!(
        pairs,
        [
            ("ptlab", "mitsuba-scalar_rgb"),
            ("ptlab-cwbvh", "mitsuba-scalar_rgb"),
            ("ptlab-cwbvh", "ptlab"),
            ("ptlab-scalar", "mitsuba-scalar_rgb"),
            ("ptlab-scalar", "ptlab")
        ]
    );
    let backends = cpu[2];
    assert_eq!(backends["runs"], "2");
    let per_run = |who: &str, run: &str| {
        rows.iter()
            .find(|x| x["run"] == run && x["renderer"] == who)
            .map(|x| f(x, "samples_per_cpu_s"))
            .unwrap()
    };
    let q: Vec<f64> = ["0", "1"]
        .iter()
        .map(|run| per_run("ptlab-cwbvh", run) / per_run("ptlab", run))
        .collect();
    assert!((f(backends, "ratio_min") / q[0].min(q[1]) - 1.0).abs() < 1e-5);
    let r = cpu[0];
    let peer_ok: Vec<_> = rows
        .iter()
        .filter(|r| r["renderer"] == "mitsuba-scalar_rgb" && r["status"] == "ok")
        .collect();
    assert_eq!(r["runs"], peer_ok.len().to_string());
    if peer_ok.len() == 2 {
        let per_run: Vec<f64> = ["0", "1"]
            .iter()
            .map(|run| {
                let get = |who: &str| {
                    rows.iter()
                        .find(|x| x["run"] == *run && x["renderer"] == who)
                        .map(|x| f(x, "samples_per_cpu_s"))
                        .unwrap()
                };
                get("ptlab") / get("mitsuba-scalar_rgb")
            })
            .collect();
        let (lo, hi) = (per_run[0].min(per_run[1]), per_run[0].max(per_run[1]));
        assert!((f(r, "ratio_min") / lo - 1.0).abs() < 1e-5);
        assert!((f(r, "ratio_max") / hi - 1.0).abs() < 1e-5);
        assert!((f(r, "ratio_median") / (0.5 * (lo + hi)) - 1.0).abs() < 1e-5);
    } else {
        assert!(r["ratio_median"].is_empty(), "{r:?}");
    }
    // Equal error: ptlab's relMSE falls from 1 to 2 spp (independent samples halve the
    // variance; the test holds a factor 1.3 against noise), and the time column exists.
    let ee = read(&res.join("tiny_equal_error.csv"));
    let e: Vec<f64> = ee
        .iter()
        .filter(|r| r["renderer"] == "ptlab:independent")
        .map(|r| f(r, "relmse"))
        .collect();
    assert_eq!(e.len(), 2);
    assert!(e[1] < e[0] / 1.3, "relMSE {e:?}");
    let tte = read(&res.join("tiny_time_to_error.csv"));
    assert_eq!(tte.len(), 2);
    assert!(f(&tte[0], "cpu_s") > 0.0, "{:?}", tte[0]);
    // The report section carries the table.
    assert!(
        stdout.contains("| cornell-box | ptlab | mitsuba-scalar_rgb |"),
        "{stdout}"
    );
    // Each ptlab renderer's backend and SIMD path are named (`wide (avx2)` or the fallback).
    assert!(
        stdout.contains("`ptlab` = wide (") && stdout.contains("`ptlab-cwbvh` = cwbvh"),
        "{stdout}"
    );
    let md = std::fs::read_to_string(res.join("tiny.md")).unwrap();
    assert_eq!(md, stdout);
}

#[test]
fn tiny_profile_with_whatever_python_is_here() {
    let out = out_dir("any");
    let stdout = run(&out, None);
    check(&out, &stdout, None);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn tiny_profile_without_mitsuba_records_the_skip() {
    let out = out_dir("none");
    let stdout = run(&out, Some("/nonexistent/python3"));
    check(&out, &stdout, Some(false));
    assert!(stdout.contains("Mitsuba peers skipped"), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}
