//! Which passes a render covers: the whole render, a range (`--passes A..B`), a shard
//! (`--shard I/K`, or `auto` from a job array's environment), or the rest of a resumed one.

use std::ops::Range;

use anyhow::{Result, bail};

/// `--shard`: an explicit `I/K` or `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSpec {
    /// Shard `index` of `count`, `index` from 0.
    Fixed {
        /// This shard, from 0.
        index: u32,
        /// How many shards.
        count: u32,
    },
    /// From `SLURM_ARRAY_TASK_*` or `JOB_COMPLETION_INDEX` (+ `--shard-count`).
    Auto,
}

/// Parses `I/K` (I from 0, I < K) or `auto`.
pub fn parse_shard(s: &str) -> Result<ShardSpec, String> {
    if s == "auto" {
        return Ok(ShardSpec::Auto);
    }
    let bad = || format!("'{s}' is not a shard (expected I/K with 0 <= I < K, e.g. 0/4, or auto)");
    let (i, k) = s.split_once('/').ok_or_else(bad)?;
    let (index, count): (u32, u32) = (i.parse().map_err(|_| bad())?, k.parse().map_err(|_| bad())?);
    if index >= count {
        return Err(bad());
    }
    Ok(ShardSpec::Fixed { index, count })
}

/// Parses `A..B` (half-open, A < B).
pub fn parse_pass_range(s: &str) -> Result<Range<u32>, String> {
    let bad = || format!("'{s}' is not a pass range (expected A..B with A < B, e.g. 0..64)");
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b): (u32, u32) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    if a >= b {
        return Err(bad());
    }
    Ok(a..b)
}

/// Resolves `auto` from the environment (`var` looks a variable up): a Slurm job array
/// (`SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN`, divided by `SLURM_ARRAY_TASK_STEP` when
/// set, of `SLURM_ARRAY_TASK_COUNT`), else a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`
/// of `--shard-count`).
pub fn resolve_shard(
    spec: ShardSpec,
    shard_count: Option<u32>,
    var: impl Fn(&str) -> Option<String>,
) -> Result<(u32, u32)> {
    let (index, count) = match spec {
        ShardSpec::Fixed { index, count } => {
            if shard_count.is_some() {
                bail!(
                    "--shard-count goes with --shard auto (this shard is given as {index}/{count})"
                );
            }
            (u64::from(index), u64::from(count))
        }
        ShardSpec::Auto => {
            let num = |name: &str| -> Result<Option<u64>> {
                match var(name) {
                    None => Ok(None),
                    Some(v) => match v.trim().parse::<u64>() {
                        Ok(n) => Ok(Some(n)),
                        Err(_) => bail!("--shard auto: {name}='{v}' is not a whole number"),
                    },
                }
            };
            if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
                if shard_count.is_some() {
                    bail!(
                        "--shard-count is for Kubernetes; under Slurm the count is SLURM_ARRAY_TASK_COUNT"
                    );
                }
                let (Some(min), Some(count)) =
                    (num("SLURM_ARRAY_TASK_MIN")?, num("SLURM_ARRAY_TASK_COUNT")?)
                else {
                    bail!(
                        "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_MIN or SLURM_ARRAY_TASK_COUNT is not"
                    );
                };
                let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
                if id < min || (id - min) % step != 0 {
                    bail!(
                        "--shard auto: task {id} is not on the array's grid (min {min}, step {step}); use an array like --array=0-{}",
                        count.saturating_sub(1)
                    );
                }
                ((id - min) / step, count)
            } else if let Some(i) = num("JOB_COMPLETION_INDEX")? {
                let Some(count) = shard_count else {
                    bail!(
                        "--shard auto with JOB_COMPLETION_INDEX needs --shard-count K (the Job's completions)"
                    );
                };
                (i, u64::from(count))
            } else {
                bail!(
                    "--shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set"
                );
            }
        }
    };
    if count == 0 || index >= count || count > u64::from(u32::MAX) {
        bail!("shard {index} of {count} is out of range (expected 0 <= I < K)");
    }
    Ok((index as u32, count as u32))
}

/// Shard `index` of `count` of `total` passes: contiguous ranges whose lengths differ by at
/// most one, in order, covering `0..total`.
pub fn shard_range(index: u32, count: u32, total: u32) -> Result<Range<u32>> {
    if count > total {
        bail!(
            "{count} shards of {total} passes: every shard needs at least one pass (give --spp >= {count})"
        );
    }
    let at = |i: u32| (u64::from(i) * u64::from(total) / u64::from(count)) as u32;
    Ok(at(index)..at(index + 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn shards_tile_the_passes() {
        for (total, count) in [(64, 4), (64, 1), (13, 5), (100, 7), (5, 5)] {
            let mut next = 0;
            for i in 0..count {
                let r = shard_range(i, count, total).unwrap();
                assert_eq!(r.start, next);
                assert!(!r.is_empty());
                next = r.end;
            }
            assert_eq!(next, total);
        }
        assert_eq!(shard_range(1, 4, 64).unwrap(), 16..32);
        assert!(shard_range(0, 5, 4).is_err());
    }

    #[test]
    fn parsers_refuse_bad_input() {
        assert_eq!(
            parse_shard("2/4"),
            Ok(ShardSpec::Fixed { index: 2, count: 4 })
        );
        assert_eq!(parse_shard("auto"), Ok(ShardSpec::Auto));
        for bad in ["4/4", "1", "a/b", "-1/4", "1/0", ""] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_pass_range("3..17"), Ok(3..17));
        for bad in ["5..5", "6..5", "..4", "1-4", "x..4"] {
            assert!(parse_pass_range(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn auto_reads_slurm_and_kubernetes() {
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            resolve_shard(ShardSpec::Auto, None, &slurm).unwrap(),
            (3, 4)
        );
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            resolve_shard(ShardSpec::Auto, None, &stepped).unwrap(),
            (3, 4)
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2")]);
        assert_eq!(
            resolve_shard(ShardSpec::Auto, Some(5), &k8s).unwrap(),
            (2, 5)
        );
        assert!(resolve_shard(ShardSpec::Auto, None, &k8s).is_err());
        assert!(resolve_shard(ShardSpec::Auto, Some(2), &k8s).is_err());
        assert!(resolve_shard(ShardSpec::Auto, None, env(&[])).is_err());
        assert!(
            resolve_shard(ShardSpec::Auto, None, env(&[("SLURM_ARRAY_TASK_ID", "x")])).is_err()
        );
        let fixed = ShardSpec::Fixed { index: 1, count: 3 };
        assert_eq!(resolve_shard(fixed, None, env(&[])).unwrap(), (1, 3));
        assert!(resolve_shard(fixed, Some(3), env(&[])).is_err());
    }
}
