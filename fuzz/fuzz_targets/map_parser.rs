#![no_main]
//! Any bytes as a map file: parsing and the world checks return errors, never panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let cfg = hfc_swarm::config::Config::default();
        let _ = hfc_swarm::world::mapgen::parse_map(text, std::path::Path::new("fuzz.toml"), &cfg);
    }
});
