//! Interrupted renders (issue 10 §3): SIGINT/SIGTERM stop `ptlab render` at a pass
//! boundary with an exact image and a checkpoint; periodic checkpoints survive `kill -9`;
//! `--resume` finishes bit-identically to an uninterrupted render and refuses another
//! job's checkpoint. The pass logic itself is tested in-process.
//!
//! The CLI tests poll for files rather than sleeping fixed times, and interrupt as soon as
//! the first checkpoint exists (after the first 1-spp pass), so they hold on a loaded
//! machine: the render has thousands of spp left when the signal comes.

use ptlab::checkpoint::{Checkpoint, PassPlan, render_passes};
use ptlab::film::Film;
use ptlab::sampler::Independent;
use ptlab::scene::{self, Scene};
use ptlab::sched::{DynamicRows, Progress, RenderJob, Scheduler, TileStack};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const SCENE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/scenes/cornell-box/scene.xml"
);
const SPP: u32 = 4096;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `ptlab render` of the test job (24x16, SPP spp, seed `seed`) to `out`, plus `extra`.
fn render_cmd(out: &Path, seed: u64, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ptlab"));
    c.args([
        "render",
        SCENE,
        "--res",
        "24x16",
        "--threads",
        "2",
        "--quiet",
    ])
    .args(["--spp", &SPP.to_string(), "--seed", &seed.to_string()])
    .arg("-o")
    .arg(out)
    .args(extra)
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    c
}

fn attr(exr: &Path, key: &str) -> String {
    let img = ptlab::film::exr_io::read_rgb(exr).unwrap();
    img.attributes
        .iter()
        .find(|(a, _)| a == key)
        .map(|(_, v)| v.clone())
        .unwrap_or_else(|| panic!("{}: no attribute {key}", exr.display()))
}

/// `ptlab.film_hash` of an uninterrupted render of the job (rendered once per test run).
fn reference_hash() -> &'static str {
    static H: OnceLock<String> = OnceLock::new();
    H.get_or_init(|| {
        let d = dir("reference");
        let out = d.join("full.exr");
        let o = render_cmd(&out, 0, &[]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(attr(&out, "ptlab.spp_completed"), SPP.to_string());
        assert!(
            !d.join("full.exr.ckpt").exists(),
            "no checkpoint left after a full render"
        );
        attr(&out, "ptlab.film_hash")
    })
}

/// Waits (up to a minute) for `path` to exist while `child` runs.
fn wait_for(path: &Path, child: &mut Child) {
    let t = Instant::now();
    while !path.exists() {
        if let Some(s) = child.try_wait().unwrap() {
            panic!("render exited ({s}) before {} appeared", path.display());
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn kill(sig: &str, child: &Child) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} failed");
}

fn resume(out: &Path, ckpt: &Path) {
    let o = render_cmd(out, 0, &["--resume", ckpt.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(attr(out, "ptlab.spp_completed"), SPP.to_string());
    assert_eq!(attr(out, "ptlab.film_hash"), reference_hash());
    assert!(
        !ckpt.exists(),
        "the resumed-from checkpoint is removed once complete"
    );
}

#[test]
fn sigint_writes_partial_image_and_checkpoint_then_resume_is_bit_identical() {
    let d = dir("sigint");
    let out = d.join("int.exr");
    let ckpt = d.join("int.exr.ckpt");
    let mut child = render_cmd(&out, 0, &["--checkpoint-every", "0"])
        .spawn()
        .unwrap();
    wait_for(&ckpt, &mut child);
    kill("-INT", &child);
    let o = child.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{msg}");
    assert!(
        msg.contains("interrupted by SIGINT")
            && msg.contains("the pass in flight was finished")
            && msg.contains("--resume"),
        "{msg}"
    );
    let done: u32 = attr(&out, "ptlab.spp_completed").parse().unwrap();
    assert!((1..SPP).contains(&done), "{done}");
    assert_eq!(attr(&out, "ptlab.spp"), SPP.to_string());
    let ck = Checkpoint::read(&ckpt).unwrap();
    assert_eq!(ck.spp_completed, done);
    assert_eq!(
        format!("{:016x}", ck.film.hash()),
        attr(&out, "ptlab.film_hash")
    );
    assert!(ck.film.pixels.iter().all(|p| p.count + p.dropped == done));
    resume(&out, &ckpt);
}

#[test]
fn sigterm_exits_143_with_the_completed_spp() {
    let d = dir("sigterm");
    let out = d.join("t.exr");
    let ckpt = d.join("custom.ckpt");
    let mut child = render_cmd(
        &out,
        0,
        &[
            "--checkpoint-every",
            "0",
            "--checkpoint",
            ckpt.to_str().unwrap(),
        ],
    )
    .spawn()
    .unwrap();
    wait_for(&ckpt, &mut child);
    kill("-TERM", &child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let done: u32 = attr(&out, "ptlab.spp_completed").parse().unwrap();
    assert!(done < SPP);
    assert_eq!(Checkpoint::read(&ckpt).unwrap().spp_completed, done);
}

/// Two SIGINTs in a row (the user who will not wait): the second abandons the pass in
/// flight if one is still running; either way the image and checkpoint agree on the spp
/// completed and resuming reaches the uninterrupted bits. Three exit at once, writing
/// nothing but the periodic checkpoint.
#[test]
fn repeated_sigint_escalates_and_stays_resumable() {
    let d = dir("sigint2");
    let out = d.join("i2.exr");
    let ckpt = d.join("i2.exr.ckpt");
    let mut child = render_cmd(&out, 0, &["--checkpoint-every", "0"])
        .spawn()
        .unwrap();
    wait_for(&ckpt, &mut child);
    kill("-INT", &child);
    kill("-INT", &child);
    let o = child.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{msg}");
    let done: u32 = attr(&out, "ptlab.spp_completed").parse().unwrap();
    assert!((1..SPP).contains(&done), "{done}");
    assert_eq!(Checkpoint::read(&ckpt).unwrap().spp_completed, done);
    resume(&out, &ckpt);

    let out3 = d.join("i3.exr");
    let ckpt3 = d.join("i3.exr.ckpt");
    let mut child = render_cmd(&out3, 0, &["--checkpoint-every", "0"])
        .spawn()
        .unwrap();
    wait_for(&ckpt3, &mut child);
    for _ in 0..3 {
        kill("-INT", &child);
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success());
    if !out3.exists() {
        // Exited on the third signal: the periodic checkpoint is intact.
        assert_eq!(o.status.code(), Some(130));
        assert!(Checkpoint::read(&ckpt3).unwrap().spp_completed >= 1);
    }
}

#[test]
fn periodic_checkpoint_survives_kill_9_and_resumes_bit_identically() {
    let d = dir("kill9");
    let out = d.join("k.exr");
    let ckpt = d.join("k.exr.ckpt");
    let mut child = render_cmd(&out, 0, &["--checkpoint-every", "0"])
        .spawn()
        .unwrap();
    wait_for(&ckpt, &mut child);
    kill("-KILL", &child);
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success());
    assert!(!out.exists(), "kill -9 writes no image");
    let ck = Checkpoint::read(&ckpt).unwrap();
    assert!((1..SPP).contains(&ck.spp_completed));
    resume(&out, &ckpt);
}

#[test]
fn resume_refuses_another_jobs_checkpoint() {
    let d = dir("mismatch");
    let out = d.join("m.exr");
    let ckpt = d.join("m.exr.ckpt");
    let mut child = render_cmd(&out, 0, &["--checkpoint-every", "0"])
        .spawn()
        .unwrap();
    wait_for(&ckpt, &mut child);
    kill("-KILL", &child);
    let _ = child.wait();
    let before = std::fs::read(&ckpt).unwrap();
    let o = render_cmd(&out, 7, &["--resume", ckpt.to_str().unwrap()])
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        msg.contains("different job") && msg.contains("seed: checkpoint 0, this command 7"),
        "{msg}"
    );
    assert_eq!(
        std::fs::read(&ckpt).unwrap(),
        before,
        "a refused checkpoint is kept"
    );
    // A different resolution is refused too, naming both fields.
    let o = Command::new(env!("CARGO_BIN_EXE_ptlab"))
        .args(["render", SCENE, "--res", "16x16", "--spp", &SPP.to_string()])
        .arg("-o")
        .arg(&out)
        .arg("--resume")
        .arg(&ckpt)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && msg.contains("width: checkpoint 24, this command 16"),
        "{msg}"
    );
    // Not a checkpoint at all.
    std::fs::write(d.join("junk.ckpt"), b"hello").unwrap();
    let o = render_cmd(
        &out,
        0,
        &["--resume", d.join("junk.ckpt").to_str().unwrap()],
    )
    .output()
    .unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && msg.contains("checkpoint"), "{msg}");
}

// ---- the pass logic, in-process ----

fn small_scene() -> Scene {
    let mut desc = scene::load(Path::new(SCENE), &[]).unwrap();
    desc.film.width = 12;
    desc.film.height = 8;
    desc.camera.width = 12;
    desc.camera.height = 8;
    Scene::build(desc).unwrap()
}

fn full_render(scene: &Scene, sampler: &Independent, spp: u32) -> Film {
    let mut film = Film::new(12, 8);
    DynamicRows::default()
        .render(&RenderJob::new(scene, sampler, 0..spp, 2), &mut film)
        .unwrap();
    film
}

#[test]
fn pass_plan_starts_at_one_grows_at_most_doubling_and_follows_the_rate() {
    let mut p = PassPlan::new(1.0);
    assert_eq!(p.next_len(100), 1);
    p.record(1, 0.0001);
    assert_eq!(p.next_len(100), 2, "fast passes at most double");
    p.record(2, 0.5);
    assert_eq!(p.next_len(100), 4);
    p.record(4, 2.0);
    assert_eq!(p.next_len(100), 2, "slow passes shrink to the target time");
    p.record(2, 100.0);
    assert_eq!(p.next_len(100), 1, "never below 1 spp");
    p.record(64, 0.0);
    assert_eq!(
        p.next_len(1000),
        128,
        "an unmeasurably fast pass still only doubles"
    );
    assert_eq!(p.next_len(3), 3, "never past the target");
}

/// Sets the stop flag once `after` work units have reported progress: a cancel in the
/// middle of a pass.
struct CancelAfter<'a> {
    units: AtomicU64,
    after: u64,
    flag: &'a AtomicBool,
}

impl Progress for CancelAfter<'_> {
    fn advance(&self, _samples: u64) {
        if self.units.fetch_add(1, Ordering::Relaxed) + 1 >= self.after {
            self.flag.store(true, Ordering::Relaxed);
        }
    }
}

#[test]
fn passes_are_exact_and_a_cancelled_pass_is_discarded() {
    let scene = small_scene();
    let sampler = Independent::new(3);
    let spp = 40;
    let reference = full_render(&scene, &sampler, spp);

    // Uninterrupted passes equal one range.
    let mut film = Film::new(12, 8);
    let mut plan = PassPlan::new(1e-9);
    let mut seen = Vec::new();
    let r = render_passes(
        &TileStack::default(),
        &RenderJob::new(&scene, &sampler, 0..spp, 2),
        &mut film,
        &mut plan,
        |_, done| {
            seen.push(done);
            Ok(())
        },
    )
    .unwrap();
    assert!(!r.cancelled && r.spp_completed == spp && r.passes as usize == seen.len());
    assert_eq!(seen.last(), Some(&spp));
    assert!(
        seen.len() > 1,
        "a tiny target time makes many passes: {seen:?}"
    );
    assert_eq!(film.hash(), reference.hash());

    // A stop in the middle of a pass (8 rows; the flag is set after the 3rd row of the
    // 3rd pass) leaves exactly the completed passes, for every pixel.
    let flag = AtomicBool::new(false);
    let progress = CancelAfter {
        units: AtomicU64::new(0),
        after: 8 * 2 + 3,
        flag: &flag,
    };
    let job = RenderJob {
        progress: &progress,
        cancel: Some(&flag),
        ..RenderJob::new(&scene, &sampler, 0..spp, 1)
    };
    let mut film = Film::new(12, 8);
    let mut plan = PassPlan::new(1e9);
    let r = render_passes(
        &DynamicRows::default(),
        &job,
        &mut film,
        &mut plan,
        |_, _| Ok(()),
    )
    .unwrap();
    assert!(r.cancelled && r.discarded_pass);
    assert_eq!((r.passes, r.spp_completed), (2, 1 + 2));
    assert_eq!(film.hash(), full_render(&scene, &sampler, 3).hash());

    // The gentle stop (first SIGINT) set at the same point lets that 3rd pass (4 spp)
    // complete and starts no 4th: the film holds exactly 1 + 2 + 4 samples per pixel.
    let finish = AtomicBool::new(false);
    let progress = CancelAfter {
        units: AtomicU64::new(0),
        after: 8 * 2 + 3,
        flag: &finish,
    };
    let job = RenderJob {
        progress: &progress,
        finish: Some(&finish),
        ..RenderJob::new(&scene, &sampler, 0..spp, 1)
    };
    let mut film = Film::new(12, 8);
    let r = render_passes(
        &DynamicRows::default(),
        &job,
        &mut film,
        &mut PassPlan::new(1e9),
        |_, _| Ok(()),
    )
    .unwrap();
    assert!(r.cancelled && !r.discarded_pass);
    assert_eq!((r.passes, r.spp_completed), (3, 1 + 2 + 4));
    assert_eq!(film.hash(), full_render(&scene, &sampler, 7).hash());

    // Resuming from there (any scheduler) reaches the uninterrupted bits.
    let job = RenderJob::new(&scene, &sampler, r.spp_completed..spp, 2);
    let r = render_passes(
        &TileStack::default(),
        &job,
        &mut film,
        &mut PassPlan::new(1.0),
        |_, _| Ok(()),
    )
    .unwrap();
    assert!(!r.cancelled && r.spp_completed == spp);
    assert_eq!(film.hash(), reference.hash());
}

#[test]
fn checkpoint_round_trips_and_names_differences() {
    let d = dir("roundtrip");
    let scene = small_scene();
    let sampler = Independent::new(1);
    let film = full_render(&scene, &sampler, 5);
    let id = ptlab::checkpoint::JobIdentity {
        scene_hash: "0123456789abcdef".into(),
        defines: vec![],
        sampler: "independent".into(),
        seed: 1,
        width: 12,
        height: 8,
        max_depth: -1,
        spp: 10,
        crate_version: env!("CARGO_PKG_VERSION").into(),
    };
    let p = d.join("c.ckpt");
    Checkpoint::new(id.clone(), 5, film.clone())
        .write(&p)
        .unwrap();
    let back = Checkpoint::read(&p).unwrap();
    assert_eq!((back.spp_completed, back.film.hash()), (5, film.hash()));
    back.check_identity(&id, &p).unwrap();
    let other = ptlab::checkpoint::JobIdentity {
        max_depth: 3,
        defines: vec!["x=1".into()],
        ..id
    };
    let e = back.check_identity(&other, &p).unwrap_err().to_string();
    assert!(
        e.contains("max_depth: checkpoint -1, this command 3") && e.contains("defines"),
        "{e}"
    );
}
