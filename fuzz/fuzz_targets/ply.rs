//! PLY reader: any byte string is a mesh or an `Error`, never a panic, a hang, or an
//! allocation the file's size cannot justify.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = ptlab::scene::ply::parse(data, std::path::Path::new("fuzz.ply"));
});
