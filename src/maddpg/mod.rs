//! MADDPG (placeholder, being written).
