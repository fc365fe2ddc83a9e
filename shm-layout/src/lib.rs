//! Shared-memory message layouts of hfc-swarm.
pub const LAYOUT_VERSION: u32 = 1;
