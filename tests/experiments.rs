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
"#;
    // 1 scene × 2 samplers × 2 seeds × 5 levels; stop inside the second combo.
    check_resume(
        env!("CARGO_BIN_EXE_convergence"),
        "conv",
        toml,
        "results/convergence/tiny.csv",
        20,
        7,
    );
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

/// A real kill, not the deterministic stop: SIGKILL the experiment once a few rows are on
/// disk (inside the first combo, so a partial combo is left), tear the last line as a
/// write cut short would, then rerun. Property held: the resumed CSV has exactly the keys
/// of an uninterrupted run, none twice, with identical metric values.
#[test]
fn convergence_survives_sigkill_mid_run() {
    let toml = r#"
[tiny]
scenes = ["cornell-box"]
max_spp = 256
replicates = 2
downsample = 2
threads = 2
[[tiny.samplers]]
name = "independent"
[[tiny.samplers]]
name = "sobol"
randomize = "owen"
"#;
    let bin = env!("CARGO_BIN_EXE_convergence");
    let csv = "results/convergence/tiny.csv";
    let expect_rows = 2 * 2 * 9; // samplers × seeds × levels 1..=256
    let dir = tmp_dir("conv-kill");
    let config = dir.join("config.toml");
    std::fs::write(&config, toml).unwrap();
    let (full, part) = (dir.join("full"), dir.join("part"));
    assert_eq!(run(bin, &config, &full, None), 0);
    let (_, full_rows) = read(&full.join(csv));
    assert_eq!(full_rows.len(), expect_rows);

    let mut child = Command::new(bin)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("--config")
        .arg(&config)
        .args(["--profile", "tiny", "--out"])
        .arg(&part)
        .env_remove("PTLAB_EXPERIMENT_MAX_ROWS")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let part_csv = part.join(csv);
    let lines = |p: &Path| {
        std::fs::read_to_string(p)
            .map(|s| s.lines().count())
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while lines(&part_csv) < 1 + 3 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the experiment finished before it could be killed"
        );
        assert!(t0.elapsed().as_secs() < 300, "no rows after 300 s");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(
        status.code().is_none(),
        "killed by a signal, not exited: {status}"
    );
    let (_, killed_rows) = read(&part_csv);
    assert!(
        (3..expect_rows).contains(&killed_rows.len()),
        "killed mid-run: {} rows",
        killed_rows.len()
    );
    // A write cut short: half a row without its newline.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&part_csv)
        .unwrap();
    std::io::Write::write_all(&mut f, b"cornell-box,independent,1,3").unwrap();
    drop(f);

    assert_eq!(run(bin, &config, &part, None), 0);
    let (_, resumed) = read(&part_csv);
    assert_eq!(resumed.len(), expect_rows);
    assert_eq!(keyed(&resumed), keyed(&full_rows));
    let _ = std::fs::remove_dir_all(dir);
}
