//! Independent check: ptlab's unscrambled Sobol points equal SciPy's
//! `qmc.Sobol(d, scramble=False)` for dimensions 1..64, first 4096 points, exactly (32-bit
//! integers). Runs `python3 scripts/check_sobol_scipy.py`; skipped with a notice only when
//! SciPy is not importable *and* `PTLAB_REQUIRE_SCIPY` is unset (CI sets it).

use ptlab::sampler::sobol::sobol_u32;
use std::io::Write;
use std::process::Command;

#[test]
fn sobol_equals_scipy() {
    let has_scipy = Command::new("python3")
        .args(["-c", "import scipy, numpy"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !has_scipy {
        if std::env::var_os("PTLAB_REQUIRE_SCIPY").is_some() {
            panic!("PTLAB_REQUIRE_SCIPY is set but `python3 -c 'import scipy, numpy'` fails");
        }
        eprintln!("NOTICE: skipping the SciPy Sobol check (python3 with scipy not found)");
        return;
    }
    let (n, d) = (4096u32, 64usize);
    let path = std::env::temp_dir().join(format!("ptlab-sobol-scipy-{}.csv", std::process::id()));
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        let header: Vec<String> = (1..=d).map(|k| format!("d{k}")).collect();
        writeln!(f, "index,{}", header.join(",")).unwrap();
        for i in 0..n {
            write!(f, "{i}").unwrap();
            for k in 0..d {
                write!(f, ",{}", sobol_u32(i, k)).unwrap();
            }
            writeln!(f).unwrap();
        }
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/check_sobol_scipy.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "SciPy disagrees:\n{text}");
}
