//! How many worker threads a parallel command (`eval`, `train`) uses: `--threads`, or one per
//! core.

/// `threads`, or the number of cores (1 if it cannot be read).
pub fn threads_or_cores(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}
