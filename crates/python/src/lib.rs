//! hfc-python: the hunt from Python. This crate is the extension module `hfc_swarm._core`
//! of the `hfc_swarm` package (built by maturin from `python/pyproject.toml`); the PettingZoo
//! environments and `VecHunt` in `python/hfc_swarm/` are thin Python over it.
//!
//! Modules: [`settings`] (keyword arguments and config files → a validated hfc-core
//! `Config`), [`hunt`] (the hunt as an environment: observation, action, team reward),
//! [`vector`] (many hunts stepped at once, over threads), [`plan`] (the MADDPG planning task
//! of `swarm train`), [`render`] (RGB and text pictures), [`error`] (errors and the Python
//! exceptions they become), [`bindings`] (the `#[pyclass]`es).
//!
//! Invariants: it depends on hfc-core alone (no transport, no tensor library; libc only for
//! VecHunt's step threads); the world, the brains, the planning episode and the observations
//! are hfc-core's own code, so what Python steps is what `swarm sim` and `swarm train` step;
//! no call panics across the FFI.

pub mod bindings;
pub mod error;
pub mod hunt;
pub mod plan;
pub mod render;
pub mod settings;
pub mod vector;

use pyo3::prelude::*;

/// The module `hfc_swarm._core`.
#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<bindings::HuntCore>()?;
    m.add_class::<bindings::PlanCore>()?;
    m.add_class::<bindings::VecHuntCore>()?;
    m.add_function(wrap_pyfunction!(bindings::run_hunt, m)?)?;
    m.add_function(wrap_pyfunction!(bindings::default_config_json, m)?)?;
    m.add("OBS_LAYOUT_VERSION", hfc_core::maddpg::OBS_LAYOUT_VERSION)?;
    Ok(())
}
