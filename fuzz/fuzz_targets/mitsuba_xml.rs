//! Mitsuba XML loader with `<include>`: the input is split at its first NUL byte into the
//! main scene and the file `inc.xml` beside it (written to a per-process temporary
//! folder), so include resolution, cycles (`inc.xml` including itself) and errors inside
//! included files are all reachable. Result: a `SceneDesc` or an `Error`, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;
use std::sync::OnceLock;

fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("ptlab-fuzz-xml-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temporary folder");
        d
    })
}

fuzz_target!(|data: &[u8]| {
    let (main, inc) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(main) = std::str::from_utf8(main) else {
        return;
    };
    let dir = dir();
    if std::fs::write(dir.join("inc.xml"), inc).is_err() {
        return;
    }
    let _ = ptlab::scene::mitsuba::load_str(main, dir, &[]);
});
