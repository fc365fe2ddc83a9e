//! The allocator tuning a training process applies once at start: candle allocates large,
//! short-lived buffers per op, which glibc would otherwise map and page-fault every time.

/// Raises glibc's mmap and trim thresholds so the large, short-lived buffers candle allocates
/// per op are reused from the heap instead of being mapped and page-faulted every time
/// (faster training: BENCHMARKS.md, "candle's thread pool and glibc's allocator"). No-op off glibc. Returns whether it applied.
pub fn tune_allocator_for_training() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const LIMIT: libc::c_int = 256 << 20;
        // SAFETY: mallopt only changes allocator tuning parameters; it is safe to call at any
        // time from any thread.
        let a = unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, LIMIT) };
        let b = unsafe { libc::mallopt(libc::M_TRIM_THRESHOLD, LIMIT) };
        a == 1 && b == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}
