//! The experiment binaries' TOML configs, parsed into the very types the binaries use
//! (`experiments/common/config.rs`, included by path): profiles or a TOML error.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
#[path = "../../experiments/common/config.rs"]
mod config;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = config::parse_profiles::<config::ConvergenceProfile>(text);
        let _ = config::parse_profiles::<config::PropertyAProfile>(text);
    }
});
