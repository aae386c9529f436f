//! MPI renders are bit-identical to single-process renders (feature `mpi`; needs
//! `mpiexec.mpich`, installed by `scripts/setup-mpi`). Ranks are oversubscribed on a
//! 2-core machine, which changes timing, never the image.
#![cfg(feature = "mpi")]

use std::path::PathBuf;
use std::process::{Command, Output};

const SCENE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/scenes/cornell-box/scene.xml"
);

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-mpi-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mpiexec() -> String {
    std::env::var("PTLAB_MPIEXEC").unwrap_or_else(|_| "mpiexec.mpich".into())
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("spawn");
    assert!(
        out.status.success(),
        "{:?} failed: {}\n{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn film_hash(exr: &std::path::Path) -> String {
    let img = ptlab::film::exr_io::read_rgb(exr).unwrap();
    let h = img
        .attributes
        .iter()
        .find(|(k, _)| k == "ptlab.film_hash")
        .expect("film hash attribute");
    h.1.clone()
}

fn common(c: &mut Command, out: &PathBuf) {
    c.args([
        "render",
        SCENE,
        "--spp",
        "3",
        "--res",
        "20x14",
        "--threads",
        "1",
        "--quiet",
        "-o",
    ])
    .arg(out);
}

fn reference_hash(d: &std::path::Path) -> String {
    let single = d.join("single.exr");
    let mut c = Command::new(env!("CARGO_BIN_EXE_ptlab"));
    common(&mut c, &single);
    run(&mut c);
    film_hash(&single)
}

/// Property: for 1–4 ranks, both protocols, with and without prefetch / master rendering,
/// and several job shapes, the gathered image hashes equal the single-process render's.
#[test]
fn master_worker_is_bit_identical_to_single_process() {
    let d = dir();
    let want = reference_hash(&d);
    let cases: &[(u32, &str, &str, &[&str])] = &[
        (1, "rounds", "rows:4", &[]),
        (2, "rounds", "rows:1", &[]),
        (3, "rounds", "tile:7x5", &["--master-renders"]),
        (4, "rounds", "rows:3", &[]),
        (2, "async", "rows:2", &[]),
        (3, "async", "tile:8x8", &["--prefetch"]),
        (4, "async", "rows:1", &["--prefetch", "--master-renders"]),
    ];
    for (i, (n, proto, job, extra)) in cases.iter().enumerate() {
        let out = d.join(format!("mw{i}.exr"));
        let mut c = Command::new(mpiexec());
        c.args(["-n", &n.to_string(), env!("CARGO_BIN_EXE_ptlab")]);
        common(&mut c, &out);
        c.args([
            "--scheduler",
            "mpi-master-worker",
            "--protocol",
            proto,
            "--job",
            job,
        ])
        .args(*extra);
        run(&mut c);
        assert_eq!(
            film_hash(&out),
            want,
            "{n} ranks, {proto}, {job}, {extra:?}"
        );
    }
}

/// Property: N interactive frames of 1 spp over statically split rows equal an N-spp
/// offline render, for every frame format (the format only changes what is displayed).
#[test]
fn interactive_static_rows_equal_offline() {
    let d = dir();
    let want = reference_hash(&d);
    for (n, fmt) in [(2, "f32"), (3, "u8"), (4, "f16")] {
        let out = d.join(format!("ia{n}.exr"));
        let stats = d.join(format!("ia{n}.json"));
        let mut c = Command::new(mpiexec());
        c.args(["-n", &n.to_string(), env!("CARGO_BIN_EXE_ptlab")]);
        common(&mut c, &out);
        c.args([
            "--scheduler",
            "mpi-static-rows",
            "--frames",
            "3",
            "--frame-format",
            fmt,
            "--stats",
        ])
        .arg(&stats);
        run(&mut c);
        assert_eq!(film_hash(&out), want, "{n} ranks, {fmt}");
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
        assert_eq!(
            s["interactive"]["frame_seconds"].as_array().unwrap().len(),
            3
        );
        let bpp = match fmt {
            "f32" => 12,
            "f16" => 6,
            _ => 3,
        };
        assert_eq!(s["interactive"]["bytes_per_frame"], 20 * 14 * bpp);
    }
}

/// A scene that fails to load on rank 0 stops every rank with rank 0's message and a
/// non-zero exit — no hang.
#[test]
fn bad_scene_stops_all_ranks() {
    let mut c = Command::new(mpiexec());
    c.args([
        "-n",
        "3",
        env!("CARGO_BIN_EXE_ptlab"),
        "render",
        "/nonexistent/scene.xml",
    ])
    .args(["--scheduler", "mpi-master-worker", "--quiet"]);
    let out = c.output().unwrap();
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains("rank 0") && msg.contains("/nonexistent/scene.xml"),
        "{msg}"
    );
}

/// PIDs of running ptlab processes whose command line mentions `marker` and whose MPI rank
/// (`PMI_RANK`, set by MPICH's Hydra) is `rank`.
fn rank_pids(marker: &str, rank: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        let cmd = String::from_utf8_lossy(&cmd);
        if cmd.contains(marker)
            && !cmd.contains("mpiexec")
            && env
                .split(|&b| b == 0)
                .any(|kv| kv == format!("PMI_RANK={rank}").as_bytes())
        {
            out.push(pid);
        }
    }
    out
}

/// A worker killed mid-render (SIGKILL) ends the whole job within 10 s with a non-zero
/// exit, and no output image is left under the final name.
#[test]
fn killed_worker_ends_the_job() {
    let d = dir();
    let out = d.join("killed.exr");
    let mut child = Command::new(mpiexec())
        .args(["-n", "3", env!("CARGO_BIN_EXE_ptlab"), "render", SCENE])
        .args([
            "--spp",
            "4096",
            "--res",
            "64x64",
            "--threads",
            "1",
            "--quiet",
            "--scheduler",
            "mpi-master-worker",
        ])
        .args(["--protocol", "async", "--job", "rows:1", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let marker = out.to_string_lossy().to_string();
    let t0 = std::time::Instant::now();
    let victim = loop {
        if let Some(&p) = rank_pids(&marker, 1).first() {
            break p;
        }
        assert!(t0.elapsed().as_secs() < 20, "rank 1 never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    std::thread::sleep(std::time::Duration::from_millis(300));
    Command::new("kill")
        .args(["-9", &victim.to_string()])
        .status()
        .unwrap();
    let killed_at = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            killed_at.elapsed().as_secs() < 10,
            "job still running 10 s after a worker was killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    assert!(!status.success());
    assert!(!out.exists(), "a killed job left an output image");
}
