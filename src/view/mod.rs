//! The live terminal view of a hunt (ratatui): the map, robots by role, the process table.
