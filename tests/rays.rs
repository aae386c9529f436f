//! The `rays` experiment on its tiny profile: it writes one row per run and backend with
//! positive in-render and raw rates whose ratio is their quotient, the raw speedup over
//! cwbvh of the same run, a summary per backend with the targets, and a report section; an
//! unknown profile is refused with the profiles the config has.

use std::collections::BTreeMap;
use std::process::Command;

fn rows(path: &std::path::Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).expect("csv exists");
    let h: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|x| {
            h.iter()
                .cloned()
                .zip(x.unwrap().iter().map(str::to_string))
                .collect()
        })
        .collect()
}

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
}

/// Every run is `ok` for both backends, traced both kinds of ray, retraced all it
/// captured (the capturing backend, cwbvh, reproducing every outcome), and reports ratio =
/// in-render rate ÷ raw rate and speedup = raw rate ÷ cwbvh's raw rate in that run; the
/// summary's medians lie within the runs' range.
#[test]
fn tiny_profile_measures_and_reports() {
    let out = std::env::temp_dir().join(format!("ptlab-rays-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_rays"))
        .args(["--profile", "tiny", "--out"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("rays runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let res = out.join("results/rays");
    let runs = rows(&res.join("tiny.csv"));
    // `embree` is measured exactly when this build has it.
    let backends: &[&str] = if cfg!(feature = "embree") {
        &["cwbvh", "wide", "embree"]
    } else {
        &["cwbvh", "wide"]
    };
    assert_eq!(runs.len(), 2 * backends.len(), "2 runs × each backend");
    for backend in backends {
        assert_eq!(runs.iter().filter(|r| r["backend"] == *backend).count(), 2);
    }
    for r in &runs {
        assert_eq!(r["status"], "ok");
        let total = num(r, "closest_rays") + num(r, "shadow_rays");
        assert!(num(r, "closest_rays") > 0.0 && num(r, "shadow_rays") > 0.0);
        assert_eq!(num(r, "captured_rays"), total, "tiny captures every ray");
        let (a, b) = (
            num(r, "in_render_rays_per_cpu_s"),
            num(r, "raw_rays_per_cpu_s"),
        );
        assert!(a > 0.0 && b > 0.0);
        assert!((num(r, "ratio_cpu") - a / b).abs() <= 1e-4 * (a / b));
        let cw = runs
            .iter()
            .find(|x| x["run"] == r["run"] && x["backend"] == "cwbvh")
            .unwrap();
        let speedup = b / num(cw, "raw_rays_per_cpu_s");
        assert!((num(r, "raw_speedup_vs_cwbvh") - speedup).abs() <= 1e-4 * speedup);
        match runs
            .iter()
            .find(|x| x["run"] == r["run"] && x["backend"] == "embree")
        {
            Some(e) => {
                let vs = b / num(e, "raw_rays_per_cpu_s");
                assert!((num(r, "raw_vs_embree") - vs).abs() <= 1e-4 * vs);
            }
            None => assert_eq!(r["raw_vs_embree"], ""),
        }
        if r["backend"] != "wide" {
            if r["backend"] == "cwbvh" {
                assert_eq!(r["raw_mismatches"], "0");
            }
            assert_eq!(r["simd"], "-");
        } else {
            assert!(["avx512", "avx2", "sse2", "scalar"].contains(&r["simd"].as_str()));
        }
    }
    let s = rows(&res.join("tiny_summary.csv"));
    assert_eq!(s.len(), backends.len(), "one summary row per backend");
    for r in &s {
        let (lo, med, hi) = (
            num(r, "ratio_min"),
            num(r, "ratio_median"),
            num(r, "ratio_max"),
        );
        assert!(lo <= med && med <= hi);
        assert_eq!(r["meets_target"], (med >= 0.7).to_string());
        let (lo, med, hi) = (
            num(r, "raw_speedup_min"),
            num(r, "raw_speedup_median"),
            num(r, "raw_speedup_max"),
        );
        assert!(lo <= med && med <= hi);
        if r["backend"] == "wide" {
            assert_eq!(r["meets_speedup_target"], (med >= 2.5).to_string());
        }
    }

    let o = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg("--out")
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        md.contains("## Rays: in-render vs raw traversal throughput"),
        "{md}"
    );
    assert!(md.contains("| cornell-box | cwbvh | 32 |"), "{md}");
    assert!(md.contains("| cornell-box | wide | 32 |"), "{md}");

    let o = Command::new(env!("CARGO_BIN_EXE_rays"))
        .args(["--profile", "nope", "--out"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no profile `nope`") && err.contains("quick"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
