//! PNG textures (`texture::bitmap::decode_png`, sRGB-decoded and raw): a bitmap or an
//! `Error`, never a panic or an allocation beyond the size limit.
#![no_main]
use libfuzzer_sys::fuzz_target;
use ptlab::texture::BitmapOptions;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.png");
    let raw = data.len() % 2 == 1;
    let options = BitmapOptions {
        raw,
        ..BitmapOptions::default()
    };
    let _ = ptlab::texture::bitmap::decode_png(data, path, options);
});
