#![no_main]
//! Any bytes as a config file: parsing and validation return errors, never panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(cfg) = hfc_swarm::config::Config::from_toml_str(text, None)
    {
        let _ = cfg.validate();
    }
});
