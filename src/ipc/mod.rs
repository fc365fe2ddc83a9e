//! iceoryx2 transport (placeholder, being written).
