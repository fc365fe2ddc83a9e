//! The crate's one error type and how it crosses into Python.
//!
//! Every failure the environments can meet is an [`EnvError`]; at the FFI boundary it becomes
//! a Python exception (`ValueError` for anything the caller passed: config keys, values,
//! shapes, seeds; `RuntimeError` for the rest). Nothing in this crate panics on input: a
//! panic would abort the interpreter's call, so every fallible step returns a `Result`.

use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

/// Why a call into the environments failed.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// A keyword argument, config file or config value was refused; the message names the key
    /// and, where there is one, its allowed range.
    #[error("{0}")]
    Config(String),
    /// An argument of the wrong shape, length or value (actions, agent index, n_envs).
    #[error("{0}")]
    Argument(String),
    /// Something that is not the caller's fault (a policy that does not load).
    #[error("{0}")]
    Internal(String),
}

impl From<hfc_core::config::ConfigError> for EnvError {
    fn from(e: hfc_core::config::ConfigError) -> Self {
        EnvError::Config(e.to_string())
    }
}

impl From<hfc_core::sim::SimError> for EnvError {
    fn from(e: hfc_core::sim::SimError) -> Self {
        EnvError::Config(e.to_string())
    }
}

impl From<hfc_core::world::WorldError> for EnvError {
    fn from(e: hfc_core::world::WorldError) -> Self {
        EnvError::Config(e.to_string())
    }
}

impl From<EnvError> for PyErr {
    fn from(e: EnvError) -> PyErr {
        match e {
            EnvError::Config(m) | EnvError::Argument(m) => PyValueError::new_err(m),
            EnvError::Internal(m) => PyRuntimeError::new_err(m),
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, EnvError>;
