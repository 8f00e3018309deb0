//! `pathlight merge`: states of one render's pass ranges → its image, bit for bit the image
//! one process would have made.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use super::outputs::{error_summary, write_outputs};
use super::{image_metadata, report_dropped};
use crate::film::{self, ERROR_GROUPS_KEY, Film, LayerSet, PassSet, StateReader};

/// Options of `pathlight merge`.
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// State files written by `pathlight render --state` (shards of one render).
    #[arg(required = true, value_name = "STATE")]
    pub states: Vec<PathBuf>,
    /// Output image(s), format by extension: .exr, .png, .hdr. Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Also write the merged state (to resume or merge further).
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
    /// Write what there is when passes are missing (and say which).
    #[arg(long)]
    pub partial: bool,
    /// Merge states from different backends, instruction sets or CPUs (their images agree
    /// within noise, not bit for bit).
    #[arg(long)]
    pub force: bool,
    /// Make dropped (NaN, infinite) samples an error.
    #[arg(long)]
    pub strict: bool,
    /// No summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Refuses a merge that would write nothing, before any file is read.
pub(super) fn check_flags(args: &MergeArgs) -> Result<()> {
    if args.outputs.is_empty() && args.state.is_none() {
        bail!("nothing to write: give -o OUT (an image) and/or --state FILE");
    }
    Ok(())
}

/// Runs `pathlight merge` (whose flags [`check_flags`] has checked): checks every header first, then streams the files one at a
/// time into one film (the memory of one state), then writes.
pub fn run(args: &MergeArgs) -> Result<()> {
    for o in &args.outputs {
        film::check_output_path(o)?;
    }
    if let Some(s) = &args.state {
        film::check_state_path(s)?;
    }
    // Pass 1: headers only. Every file must agree with the first and hold passes no other
    // file holds.
    let first = StateReader::open(&args.states[0])?;
    let base = first.header().clone();
    let mut all = PassSet::new();
    let mut owner: Vec<(std::ops::Range<u32>, PathBuf)> = Vec::new();
    for path in &args.states {
        let r = StateReader::open(path)?;
        let h = r.header();
        if let Some((what, a, b)) = h.mismatch(&base, !args.force) {
            if what == ERROR_GROUPS_KEY {
                bail!(
                    "{}: {a} error group{}, but {} has {b} (renders with and without --error-estimate do not merge: their samples differ)",
                    path.display(),
                    if a == "1" { "" } else { "s" },
                    args.states[0].display()
                );
            }
            bail!(
                "{}: {what} is {a}, but {} has {b} (not a shard of the same render{})",
                path.display(),
                args.states[0].display(),
                if args.force {
                    ""
                } else {
                    "; --force merges across backends and CPUs"
                }
            );
        }
        for range in r.passes().ranges() {
            if let Err(o) = all.insert(range.clone()) {
                let other = owner
                    .iter()
                    .find(|(q, _)| q.start < o.end && o.start < q.end)
                    .map_or_else(|| path.clone(), |(_, p)| p.clone());
                bail!(
                    "{}: passes {}..{} overlap passes {}..{} of {}",
                    path.display(),
                    range.start,
                    range.end,
                    o.start,
                    o.end,
                    other.display()
                );
            }
            owner.push((range.clone(), path.clone()));
        }
    }
    // An adaptive render is merged round by round: complete up to the end of the last
    // round its shards are of (or of the passes held, for merged states alone).
    let adaptive = base.settings.contains_key(film::ADAPTIVE_KEY);
    let end = if adaptive {
        let mut end = all.ranges().last().map_or(0, |r| r.end);
        for path in &args.states {
            if let Some([_, e]) = StateReader::open(path)?.header().round {
                end = end.max(e);
            }
        }
        end
    } else {
        base.total_passes
    };
    let missing = all.missing(end);
    if !missing.ranges().is_empty() && !args.partial {
        bail!(
            "passes {missing} of {} are missing (held: {all}); render them, or merge with --partial",
            end
        );
    }
    // Pass 2: the data, one file at a time.
    let layers: LayerSet = match base.settings.get("layers") {
        Some(l) => l
            .parse()
            .map_err(|e| anyhow::anyhow!("{}: layers: {e}", args.states[0].display()))?,
        None => LayerSet::NONE,
    };
    let mut film = Film::with_layout(
        base.width as usize,
        base.height as usize,
        base.surface_layers,
        first.error_groups(),
    );
    for path in &args.states {
        StateReader::open(path)?.add_into(&mut film)?;
    }
    let meta = image_metadata(&base, film.passes());
    write_outputs(&film, layers, &args.outputs, &meta)?;
    if let Some(s) = &args.state {
        let mut header = base.clone();
        header.target = [0, base.total_passes];
        header.round = None;
        header.outputs = args
            .outputs
            .iter()
            .map(|o| o.display().to_string())
            .collect();
        film::write_state(&film, &header, s)?;
    }
    if !missing.ranges().is_empty() {
        eprintln!(
            "partial: passes {missing} of {} are missing; the image holds {} passes",
            end,
            film.passes()
        );
    }
    if !args.quiet {
        eprintln!(
            "merged {} states: {} of {} passes ({all}); {}; {} dropped samples",
            args.states.len(),
            film.passes(),
            base.total_passes,
            error_summary(&film, film.error_estimate()),
            film.dropped()
        );
    }
    report_dropped(&film, args.strict)
}
