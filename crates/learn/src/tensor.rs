//! candle's errors as [`MaddpgError::Tensor`].
//!
//! The error type lives in `hfc-core`, which does not depend on candle (so the core, the
//! recorder and the runtime compile while candle does); a `From<candle_core::Error>` impl
//! can therefore live in neither crate, and every candle call of the learner ends in
//! `.tensor()?` instead of a bare `?`.

use crate::error::{MaddpgError, Result};

/// Turns a candle result into the learner's.
pub trait TensorResult<T> {
    /// The value, or the candle error boxed into [`MaddpgError::Tensor`].
    fn tensor(self) -> Result<T>;
}

impl<T> TensorResult<T> for candle_core::Result<T> {
    fn tensor(self) -> Result<T> {
        self.map_err(|e| MaddpgError::Tensor(Box::new(e)))
    }
}
