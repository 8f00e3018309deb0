//! The process's own memory figures, from `/proc/self/status` (Linux).
#![forbid(unsafe_code)]

use anyhow::{Context, Result, anyhow};

/// A `/proc/self/status` field in bytes (`VmRSS`: resident now, `VmHWM`: the peak).
pub fn status_bytes(field: &str) -> Result<u64> {
    let text = std::fs::read_to_string("/proc/self/status")
        .context("reading /proc/self/status (memory is measured on Linux only)")?;
    let line = text
        .lines()
        .find(|l| l.starts_with(field) && l[field.len()..].starts_with(':'))
        .ok_or_else(|| anyhow!("no {field} in /proc/self/status"))?;
    let kb: u64 = line[field.len() + 1..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .with_context(|| format!("bad {field} line: {line}"))?;
    Ok(kb * 1024)
}
