//! The fuzz targets of `fuzz/` (cargo-fuzz, libFuzzer) as a plain-`cargo` driver: the same
//! library entry points fed the seed corpus `fuzz/corpus/<target>/`, the crash
//! regressions `fuzz/regressions/<target>/`, and deterministic mutations of them
//! (bit flips, byte and number substitutions, chunk deletion, duplication and splicing —
//! the mutations libFuzzer starts from).
//!
//! Property held: every input is a value or an `Error`, never a panic, and never slow
//! (a hang or an allocation a header promised shows up as a slow input).
//! `every_target_survives_its_corpus_and_mutations` runs a fixed, small number of
//! mutations in every test run; `fuzz_for_a_while` (ignored) runs each target for
//! `PTLAB_FUZZ_SECS` seconds (default 60) and writes any panicking input to
//! `target/fuzz-crashes/<target>/` — see `docs/FUZZING.md`.

use ptlab::texture::BitmapOptions;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[allow(dead_code)]
#[path = "../experiments/common/config.rs"]
mod config;

/// A target: its name (the `fuzz/fuzz_targets/<name>.rs` it mirrors) and its body.
type Target = (&'static str, fn(&[u8]));

fn xml_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ptlab-fuzz-xml-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `fuzz_targets/mitsuba_xml.rs`: the input up to its first NUL is the scene, the rest the
/// file `inc.xml` beside it.
fn mitsuba_xml(data: &[u8]) {
    let (main, inc) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(main) = std::str::from_utf8(main) else {
        return;
    };
    let dir = xml_dir();
    std::fs::write(dir.join("inc.xml"), inc).unwrap();
    let _ = ptlab::scene::mitsuba::load_str(main, &dir, &[]);
}

fn ply(data: &[u8]) {
    let _ = ptlab::scene::ply::parse(data, Path::new("fuzz.ply"));
}

fn obj(data: &[u8]) {
    let flip = data.first().is_some_and(|b| b & 1 == 1);
    let _ = ptlab::scene::obj::parse(data, Path::new("fuzz.obj"), flip);
}

fn exr_texture(data: &[u8]) {
    let _ = ptlab::texture::bitmap::decode_exr(data, Path::new("fuzz.exr"), Default::default());
}

fn png_texture(data: &[u8]) {
    let options = BitmapOptions {
        raw: data.len() % 2 == 1,
        ..BitmapOptions::default()
    };
    let _ = ptlab::texture::bitmap::decode_png(data, Path::new("fuzz.png"), options);
}

fn experiment_config(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = config::parse_profiles::<config::ConvergenceProfile>(text);
        let _ = config::parse_profiles::<config::PropertyAProfile>(text);
    }
}

/// `fuzz_targets/serialized.rs`: shape 0, as `<shape type="serialized">` defaults to.
fn serialized(data: &[u8]) {
    let _ = ptlab::scene::serialized::parse(data, Path::new("fuzz.serialized"), 0);
}

const TARGETS: [Target; 7] = [
    ("mitsuba_xml", mitsuba_xml),
    ("ply", ply),
    ("obj", obj),
    ("exr_texture", exr_texture),
    ("png_texture", png_texture),
    ("experiment_config", experiment_config),
    ("serialized", serialized),
];

/// SplitMix64: a tiny deterministic generator, so a failure reproduces from its seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Numbers that break parsers: huge counts, negatives, non-finite floats, overflow.
const NUMBERS: [&str; 12] = [
    "0",
    "-1",
    "1000000000000",
    "4294967296",
    "18446744073709551615",
    "nan",
    "inf",
    "-inf",
    "1e39",
    "1e-45",
    "99999999999999999999999",
    "2147483648",
];

/// One mutation of `input` (another corpus file `other` may be spliced in).
fn mutate(input: &[u8], other: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = [0u8, 0xff, 0x7f, 0x80, b'9', b'<', b'"', b'\n'][rng.below(8)];
            }
            2 if n > 0 => {
                // Delete a chunk (truncation when it reaches the end).
                let i = rng.below(n);
                let len = 1 + rng.below((n - i).min(64));
                v.drain(i..i + len);
            }
            3 if n > 0 => {
                // Duplicate a chunk in place.
                let i = rng.below(n);
                let len = 1 + rng.below((n - i).min(64));
                let chunk = v[i..i + len].to_vec();
                let at = rng.below(v.len() + 1);
                v.splice(at..at, chunk);
            }
            4 => {
                // Replace a run of digits by a hostile number (or insert one).
                let num = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
                let digits: Vec<usize> = (0..n).filter(|&i| v[i].is_ascii_digit()).collect();
                if digits.is_empty() {
                    let at = rng.below(n + 1);
                    v.splice(at..at, num.iter().copied());
                } else {
                    let s = digits[rng.below(digits.len())];
                    let e = (s..n).find(|&i| !v[i].is_ascii_digit()).unwrap_or(n);
                    v.splice(s..e, num.iter().copied());
                }
            }
            5 if !other.is_empty() => {
                // Splice: a prefix of this file and a suffix of another.
                let cut = rng.below(n + 1);
                let from = rng.below(other.len());
                v.truncate(cut);
                v.extend_from_slice(&other[from..]);
            }
            6 if n > 0 => {
                // Overwrite 4 or 8 bytes with an extreme binary value (binary headers).
                let w = if rng.below(2) == 0 { 4 } else { 8 };
                let i = rng.below(n);
                let val: u64 = [0, u64::MAX, 1 << 31, 1 << 40, 0x7fc0_0000][rng.below(5)];
                for (k, b) in val.to_le_bytes().iter().take(w).enumerate() {
                    if let Some(x) = v.get_mut(i + k) {
                        *x = *b;
                    }
                }
            }
            _ => {
                let at = rng.below(n + 1);
                let b = rng.next() as u8;
                v.insert(at, b);
            }
        }
    }
    v
}

fn files(dir: &Path) -> Vec<Vec<u8>> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = rd.map(|e| e.unwrap().path()).collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// The seed corpus and the crash regressions of `name`.
fn corpus(name: &str) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut c = files(&root.join("corpus").join(name));
    c.extend(files(&root.join("regressions").join(name)));
    assert!(!c.is_empty(), "no seed corpus for {name}");
    c
}

/// What one target's run found.
#[derive(Default)]
struct Found {
    execs: u64,
    panics: Vec<(Vec<u8>, String)>,
    slowest: (Duration, Vec<u8>),
}

/// Runs `target` on its corpus, then on mutations until `execs` runs or `budget` passes.
fn run_target(name: &str, target: fn(&[u8]), seed: u64, execs: u64, budget: Duration) -> Found {
    let seeds = corpus(name);
    let mut rng = Rng(seed);
    let mut found = Found::default();
    let t0 = Instant::now();
    // Mutants that are still valid enough to parse are kept as further seeds, a little
    // like libFuzzer's corpus growth (without coverage feedback), bounded.
    let mut pool = seeds.clone();
    let mut i = 0u64;
    while i < execs && t0.elapsed() < budget {
        let input = if (i as usize) < seeds.len() {
            seeds[i as usize].clone()
        } else {
            let a = &pool[rng.below(pool.len())];
            let b = &pool[rng.below(pool.len())];
            mutate(a, b, &mut rng)
        };
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| target(&input)));
        let dt = t.elapsed();
        if let Err(e) = r {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            found.panics.push((input.clone(), msg));
        }
        if dt > found.slowest.0 {
            found.slowest = (dt, input.clone());
        }
        if pool.len() < 512 && rng.below(16) == 0 {
            pool.push(input);
        }
        i += 1;
    }
    found.execs = i;
    found
}

fn report(name: &str, f: &Found, save: Option<&Path>) -> Vec<String> {
    let mut problems = Vec::new();
    eprintln!(
        "{name}: {} execs, {} panics, slowest input {:.1} ms ({} bytes)",
        f.execs,
        f.panics.len(),
        f.slowest.0.as_secs_f64() * 1e3,
        f.slowest.1.len()
    );
    for (k, (input, msg)) in f.panics.iter().enumerate() {
        if let Some(dir) = save {
            let d = dir.join(name);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join(format!("crash-{k}")), input).unwrap();
        }
        problems.push(format!("{name}: panic `{msg}` on {} bytes", input.len()));
    }
    // A parse of a few-kB input that takes a second is a hang or a runaway allocation.
    if f.slowest.0 > Duration::from_secs(1) {
        if let Some(dir) = save {
            let d = dir.join(name);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("slow"), &f.slowest.1).unwrap();
        }
        problems.push(format!(
            "{name}: an input took {:.2} s",
            f.slowest.0.as_secs_f64()
        ));
    }
    problems
}

#[test]
fn every_target_survives_its_corpus_and_mutations() {
    // Panics are caught and reported; keep the default hook from printing each one.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut problems = Vec::new();
    for (k, (name, target)) in TARGETS.iter().enumerate() {
        let f = run_target(name, *target, 1 + k as u64, 300, Duration::from_secs(60));
        problems.extend(report(name, &f, None));
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(xml_dir());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Run with `PTLAB_FUZZ_SECS=180 PTLAB_FUZZ_TARGET=ply cargo test --release --test
/// fuzz_inputs -- --ignored --nocapture` (docs/FUZZING.md).
#[test]
#[ignore]
fn fuzz_for_a_while() {
    let secs: u64 = std::env::var("PTLAB_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let only = std::env::var("PTLAB_FUZZ_TARGET").ok();
    let seed: u64 = std::env::var("PTLAB_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed);
    let save = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-crashes");
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut problems = Vec::new();
    for (name, target) in TARGETS
        .iter()
        .filter(|(n, _)| only.as_deref().is_none_or(|o| o == *n))
    {
        let f = run_target(name, *target, seed, u64::MAX, Duration::from_secs(secs));
        problems.extend(report(name, &f, Some(&save)));
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(xml_dir());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
