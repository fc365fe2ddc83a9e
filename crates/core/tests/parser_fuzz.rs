//! The config and map parsers under random input (the proptest twin of the cargo-fuzz targets
//! in `fuzz/`): every input gives a value or an error, never a panic; a config that validates
//! builds a world or refuses with an error.

use hfc_core::config::Config;
use hfc_core::world::mapgen::parse_map;
use proptest::prelude::*;
use std::path::Path;

/// TOML-shaped text: known keys and tables with random values, plus noise.
fn toml_like() -> impl Strategy<Value = String> {
    let key = prop::sample::select(vec![
        "hunters",
        "strategy",
        "planner",
        "scenario",
        "[world]",
        "width",
        "height",
        "obstacle_count",
        "obstacle_size",
        "robot_radius",
        "max_speed",
        "tick_dt",
        "[hfc]",
        "lambda",
        "psi",
        "sigma",
        "step_factor",
        "[capture]",
        "min_hunters",
        "radius",
        "[swarm]",
        "deadline_ms",
        "restart_window_s",
        "max_restarts",
        "[[obstacle]]",
        "kind",
        "center",
        "half_extents",
        "starts",
        "target_start",
    ]);
    let value = prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("\"disc\"".to_string()),
        Just("\"box\"".to_string()),
        Just("\"hfc\"".to_string()),
        (any::<f32>(), any::<f32>()).prop_map(|(a, b)| format!("[{a:?}, {b:?}]")),
        "[ -~]{0,12}",
    ];
    prop::collection::vec((key, value), 0..12).prop_map(|kv| {
        kv.into_iter()
            .map(|(k, v)| {
                if k.starts_with('[') {
                    format!("{k}\n")
                } else {
                    format!("{k} = {v}\n")
                }
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn config_parser_never_panics(text in toml_like()) {
        if let Ok(cfg) = Config::from_toml_str(&text, None)
            && cfg.validate().is_ok()
            && cfg.world.obstacle_count <= 30
        {
            let _ = hfc_core::world::World::new(&cfg, 0);
        }
    }

    #[test]
    fn map_parser_never_panics(text in toml_like()) {
        let _ = parse_map(&text, Path::new("random.toml"), &Config::default());
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = Config::from_toml_str(&text, None);
        let _ = parse_map(&text, Path::new("bytes.toml"), &Config::default());
    }
}
