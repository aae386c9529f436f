//! Mitsuba `serialized` meshes (zlib-compressed shapes): a mesh or an `Error`; a header
//! claiming more vertices than the stream can hold is refused before allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.serialized");
    // Shape index 0 of the file, as `<shape type="serialized">` defaults to.
    let _ = ptlab::scene::serialized::parse(data, path, 0);
});
