//! EXR textures and environment maps (`texture::bitmap::decode_exr`): a bitmap or an
//! `Error`; a header claiming an absurd data window is refused before allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;
use ptlab::texture::BitmapOptions;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.exr");
    let _ = ptlab::texture::bitmap::decode_exr(data, path, BitmapOptions::default());
});
