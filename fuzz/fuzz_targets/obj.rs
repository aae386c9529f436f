//! OBJ reader (both uv conventions): a mesh or an `Error`, never a panic or a hang.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.obj");
    let flip = data.first().is_some_and(|b| b & 1 == 1);
    let _ = ptlab::scene::obj::parse(data, path, flip);
});
