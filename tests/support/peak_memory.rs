//! Peak resident memory of this test process, for the test binaries that run alone
//! (`memory_bounds.rs`, `tiled_memory.rs`): read from /proc, and reset between their cases.

/// Peak resident memory of this process (`VmHWM`) in KiB.
pub fn peak_rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = s.lines().find(|l| l.starts_with("VmHWM:")).expect("VmHWM");
    line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("a number")
}

/// Resets the peak to the current resident memory (Linux's `clear_refs` value 5) and returns it.
pub fn reset_peak() -> u64 {
    std::fs::write("/proc/self/clear_refs", "5").expect("reset the peak through /proc/self/clear_refs");
    peak_rss_kib()
}
