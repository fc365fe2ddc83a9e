//! Configuration from Python: the hunt's [`Config`] built from an optional TOML file and the
//! environment's keyword arguments, then validated by hfc-core.
//!
//! A keyword names one config key, in any of three spellings: dotted (`"world.max_speed"`,
//! through `**{...}`), flat with underscores (`world_max_speed`; resolved against the key
//! tree, so `train_observation_rays` is `train.observation.rays`), or a whole table as a dict
//! (`world={"max_speed": 3.0}`). Overrides apply in order on top of the file (or the
//! defaults). Invariants: an unknown key, a value of the wrong type and a value out of range
//! are all errors whose message names the dotted key (the range check is
//! `Config::validate`'s, so the message is the one `swarm config --check` prints); a `Config`
//! returned from here has passed `validate()`. The key tree is the config's JSON form
//! completed from `DEFAULT_CONFIG_TOML`, so keys serde omits at their defaults are keys too.

use crate::error::{EnvError, Result};
use hfc_core::config::{Config, DEFAULT_CONFIG_TOML};
use serde_json::{Map, Value};
use std::path::Path;
use std::sync::OnceLock;

/// The validated config of `file` (or the defaults) with `overrides` (a JSON object of
/// keyword → value, in the caller's order) applied.
pub fn build_config(file: Option<&Path>, overrides: &str) -> Result<Config> {
    let base = match file {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    let mut tree = serde_json::to_value(&base)
        .map_err(|e| EnvError::Internal(format!("config does not serialize: {e}")))?;
    // Keys serde leaves out at their defaults (the policy spec's newer action bounds, …) are
    // still keys: take them from the commented default file, which lists every key (parsed
    // once per process).
    static EVERY_KEY: OnceLock<std::result::Result<Value, String>> = OnceLock::new();
    let every_key = EVERY_KEY
        .get_or_init(|| toml::from_str(DEFAULT_CONFIG_TOML).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|e| EnvError::Internal(format!("the default config does not parse: {e}")))?;
    add_missing(&mut tree, every_key);
    let overrides: Map<String, Value> = serde_json::from_str(overrides)
        .map_err(|e| EnvError::Argument(format!("config overrides are not a JSON object: {e}")))?;
    for (key, value) in overrides {
        let path = resolve(&tree, &key).ok_or_else(|| {
            EnvError::Config(format!(
                "unknown config key `{key}` (keyword arguments are config keys such as \
                 `hunters`, `world_max_speed` or `world={{\"max_speed\": 3.0}}`; \
                 `swarm config --print-default` lists them all)"
            ))
        })?;
        let dotted = path.join(".");
        set(&mut tree, &path, value, &dotted)?;
        // Check the type now, so the error names this key rather than a later one.
        serde_json::from_value::<Config>(tree.clone())
            .map_err(|e| EnvError::Config(format!("invalid config: `{dotted}`: {e}")))?;
    }
    let cfg: Config = serde_json::from_value(tree)
        .map_err(|e| EnvError::Config(format!("invalid config: {e}")))?;
    cfg.validate()?;
    Ok(cfg)
}

/// Inserts into `tree` every key of `defaults` it lacks, with its default value, at any depth.
fn add_missing(tree: &mut Value, defaults: &Value) {
    let (Some(t), Some(d)) = (tree.as_object_mut(), defaults.as_object()) else {
        return;
    };
    for (k, dv) in d {
        match t.get_mut(k) {
            Some(tv) => add_missing(tv, dv),
            None => {
                t.insert(k.clone(), dv.clone());
            }
        }
    }
}

/// The path of `key` in `tree`: dotted, or flat with underscores between the parts.
fn resolve(tree: &Value, key: &str) -> Option<Vec<String>> {
    if key.contains('.') {
        let parts: Vec<String> = key.split('.').map(str::to_string).collect();
        let mut node = tree;
        for p in &parts {
            node = node.as_object()?.get(p)?;
        }
        return Some(parts);
    }
    resolve_flat(tree, key)
}

fn resolve_flat(node: &Value, flat: &str) -> Option<Vec<String>> {
    let obj = node.as_object()?;
    if obj.contains_key(flat) {
        return Some(vec![flat.to_string()]);
    }
    obj.iter().find_map(|(k, child)| {
        let rest = flat.strip_prefix(k.as_str())?.strip_prefix('_')?;
        let mut path = resolve_flat(child, rest)?;
        path.insert(0, k.clone());
        Some(path)
    })
}

/// Sets `path` to `value`; a dict given for a table is merged key by key (each checked).
fn set(tree: &mut Value, path: &[String], value: Value, dotted: &str) -> Result<()> {
    let mut node = tree;
    for p in path {
        node = node
            .get_mut(p)
            .ok_or_else(|| EnvError::Config(format!("unknown config key `{dotted}`")))?;
    }
    match (node.as_object_mut(), value) {
        (Some(table), Value::Object(entries)) => {
            for (k, v) in entries {
                let sub = format!("{dotted}.{k}");
                if !table.contains_key(&k) {
                    return Err(EnvError::Config(format!("unknown config key `{sub}`")));
                }
                let child = table
                    .get_mut(&k)
                    .ok_or_else(|| EnvError::Config(format!("unknown config key `{sub}`")))?;
                set(child, &[], v, &sub)?;
            }
            Ok(())
        }
        (Some(_), v) => Err(EnvError::Config(format!(
            "invalid config: `{dotted}` is a table; give a dict, not {v}"
        ))),
        (None, v) => {
            *node = v;
            Ok(())
        }
    }
}
