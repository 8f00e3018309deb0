//! Peak memory of a backend build, measured in a fresh child process per scale step.
//!
//! A fresh process is needed because the allocator keeps memory freed by earlier steps
//! and hands it out again without the resident set growing, so an in-process
//! measurement after the first step would under-count. The child (`pathlight bench
//! --probe-memory BACKEND --probe-triangles N`) generates the scale scene, resets its
//! peak resident set (`echo 5 > /proc/self/clear_refs`, so the scene generator's own
//! temporaries do not count), builds the backend and prints one line with the numbers;
//! the parent parses it.
//!
//! * `scene` — resident growth from generating the scene (the mesh the renderer keeps);
//! * `build peak` — peak resident growth while building the backend (its structure plus
//!   every build temporary);
//! * `total` = `scene + build peak`: the process's peak for holding the scene and the
//!   backend, the number the bytes-per-triangle target is judged on.

use crate::accel::{self, BackendKind};
use crate::procstat::status_bytes;
use crate::scene::scale_scene;
use anyhow::{Context, Result, anyhow, bail};
use std::process::Command;

/// Memory of one backend build over one scale step, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryProbe {
    /// Triangles in the scene.
    pub triangles: usize,
    /// Resident growth from generating the scene.
    pub scene: u64,
    /// Peak resident growth during the build.
    pub build_peak: u64,
    /// Resident growth kept after the build (the structure itself).
    pub retained: u64,
    /// False when the peak could not be reset after generating the scene: `build_peak`
    /// then also includes the generator's temporaries (an over-estimate).
    pub peak_reset: bool,
}

impl MemoryProbe {
    /// Scene plus build peak, per triangle.
    pub fn total_per_triangle(&self) -> f64 {
        (self.scene + self.build_peak) as f64 / self.triangles.max(1) as f64
    }

    /// Build peak alone, per triangle.
    pub fn build_per_triangle(&self) -> f64 {
        self.build_peak as f64 / self.triangles.max(1) as f64
    }
}

/// The child's side: measure one build and print it as one `probe …` line.
pub fn probe_child(kind: BackendKind, triangles: usize) -> Result<()> {
    let rss0 = status_bytes("VmRSS")?;
    let scene = scale_scene(triangles);
    let rss1 = status_bytes("VmRSS")?;
    let peak_reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let base = if peak_reset {
        rss1
    } else {
        // Without a reset the peak includes the generator; measure from before it.
        rss0
    };
    let accel = accel::build(kind, &scene)?;
    let hwm = status_bytes("VmHWM")?;
    let rss2 = status_bytes("VmRSS")?;
    drop(accel);
    println!(
        "probe triangles={} scene={} build_peak={} retained={} peak_reset={}",
        scene.triangle_count(),
        rss1.saturating_sub(rss0),
        hwm.saturating_sub(base),
        rss2.saturating_sub(rss1),
        peak_reset as u8
    );
    Ok(())
}

/// Parses the child's `probe …` line.
fn parse_probe(out: &str) -> Result<MemoryProbe> {
    let line = out
        .lines()
        .find(|l| l.starts_with("probe "))
        .ok_or_else(|| anyhow!("the memory probe printed no result"))?;
    let field = |name: &str| -> Result<u64> {
        line.split_whitespace()
            .find_map(|kv| kv.strip_prefix(name)?.strip_prefix('='))
            .ok_or_else(|| anyhow!("the memory probe printed no {name}"))?
            .parse()
            .with_context(|| format!("bad {name} in `{line}`"))
    };
    Ok(MemoryProbe {
        triangles: field("triangles")? as usize,
        scene: field("scene")?,
        build_peak: field("build_peak")?,
        retained: field("retained")?,
        peak_reset: field("peak_reset")? == 1,
    })
}

/// The parent's side: run this executable as a probe child and read its result.
pub fn probe(kind: BackendKind, triangles: usize) -> Result<MemoryProbe> {
    let exe = std::env::current_exe().context("locating the pathlight executable")?;
    let out = Command::new(exe)
        .args(["bench", "--probe-memory", kind.name(), "--probe-triangles"])
        .arg(triangles.to_string())
        .output()
        .context("starting the memory probe")?;
    if !out.status.success() {
        bail!(
            "the memory probe ({kind}, {triangles} triangles) failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    parse_probe(&String::from_utf8_lossy(&out.stdout))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_probe_line() {
        let p = parse_probe(
            "noise\nprobe triangles=1000 scene=24000 build_peak=100000 retained=80000 peak_reset=1\n",
        )
        .unwrap();
        assert_eq!(p.triangles, 1000);
        assert_eq!(p.total_per_triangle(), 124.0);
        assert_eq!(p.build_per_triangle(), 100.0);
        assert!(p.peak_reset);
        assert!(parse_probe("probe triangles=1").is_err());
        assert!(parse_probe("").is_err());
    }

    #[test]
    fn reads_its_own_status() {
        if cfg!(target_os = "linux") {
            let rss = status_bytes("VmRSS").unwrap();
            let hwm = status_bytes("VmHWM").unwrap();
            assert!(rss > 0 && hwm >= rss / 2, "{rss} {hwm}");
        }
    }
}
