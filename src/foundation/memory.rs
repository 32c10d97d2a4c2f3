//! The memory budget: work whose memory grows with the input is estimated
//! before it allocates and refused over the budget, with the figure, so a
//! wrong unit or voxel size gives a message instead of exhausting the
//! machine (a failed Rust allocation aborts the process; the kernel's
//! out-of-memory killer gives no message at all).
//!
//! The budget is one per process, like a resource limit: the application
//! sets it once from `[limits] memory_gb` ([`set_limit`]); unset, it is
//! [`DEFAULT_SHARE`] of the memory available when first asked (the smaller
//! of `MemAvailable` and the cgroup's limit). Each check compares one
//! stage's estimate of one element with the whole budget, so whether a
//! stage is refused does not depend on the thread count.
//!
//! Estimates are the bytes of the stage's peak working set, from the sizes
//! of its data structures (see each stage's `memory_estimate`), rounded up.

use crate::foundation::error::{Error, MemoryHint, Result};
use std::sync::atomic::{AtomicU64, Ordering};

/// Share of the available memory the budget defaults to.
pub const DEFAULT_SHARE: f64 = 0.5;

/// Bytes; 0: not set yet.
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// Sets the process's budget: `Some(bytes)`, or `None` for the default
/// share of the available memory.
pub fn set_limit(bytes: Option<u64>) {
    LIMIT.store(bytes.unwrap_or_else(default_limit).max(1), Ordering::Relaxed);
}

/// The budget, bytes.
pub fn limit_bytes() -> u64 {
    match LIMIT.load(Ordering::Relaxed) {
        0 => {
            let limit = default_limit().max(1);
            LIMIT.store(limit, Ordering::Relaxed);
            limit
        }
        limit => limit,
    }
}

/// Refuses `estimate_bytes` of `stage` over the budget. `extent_m` is the
/// object's largest extent (for the unit question when it is implausible).
pub fn check(stage: &'static str, estimate_bytes: f64, extent_m: f64, hint: MemoryHint) -> Result<()> {
    let limit = limit_bytes();
    if estimate_bytes <= limit as f64 {
        return Ok(());
    }
    Err(Error::MemoryLimit {
        stage,
        estimate_bytes: estimate_bytes.min(u64::MAX as f64) as u64,
        limit_bytes: limit,
        extent_m,
        hint,
    })
}

/// How far over the budget `estimate_bytes` is (≥ 1 when refused).
pub fn excess(estimate_bytes: f64) -> f64 {
    estimate_bytes / limit_bytes() as f64
}

fn default_limit() -> u64 {
    (available_bytes() as f64 * DEFAULT_SHARE) as u64
}

/// The memory this process can still get: `MemAvailable`, and under a
/// cgroup (v2 or v1) its limit less its usage, whichever is smaller;
/// 8 GiB where neither can be read.
pub fn available_bytes() -> u64 {
    let read = |path: &str| std::fs::read_to_string(path).ok();
    let number = |text: Option<String>| text.and_then(|t| t.trim().parse::<u64>().ok());
    let meminfo = read("/proc/meminfo").and_then(|t| {
        t.lines().find_map(|l| l.strip_prefix("MemAvailable:")?.trim().strip_suffix("kB")?.trim().parse::<u64>().ok())
    });
    let mut available = meminfo.map(|kb| kb * 1024);
    let cgroups = [
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"),
    ];
    for (limit, usage) in cgroups {
        if let (Some(l), Some(u)) = (number(read(limit)), number(read(usage))) {
            let free = l.saturating_sub(u);
            available = Some(available.map_or(free, |a| a.min(free)));
        }
    }
    available.unwrap_or(8 << 30)
}
