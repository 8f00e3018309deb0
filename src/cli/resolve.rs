//! What a render is: its settings (flags, or the resumed state's) and which passes it
//! covers (the whole render, a range, a shard, or the rest of a resumed one).

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;
use std::str::FromStr;

use anyhow::{Result, bail};

use super::DEFAULT_SPP;
use super::plan::{resolve_shard, shard_range};
use super::render::RenderArgs;
use crate::accel::embree::Isa;
use crate::accel::{self, BackendKind};
use crate::film::{
    AdaptiveRule, ErrorGroups, Film, Format, Layer, LayerSet, StateHeader, StateReader,
};
use crate::integrator::{PathLoop, Roulette, Strategy, THROUGHPUT_RR_START};
use crate::material::Microfacet;
use crate::sampler::SamplerKind;

/// A flag's value, the value saved in the state being resumed, or the default; a flag that
/// contradicts the state is an error.
pub(super) fn pick<T>(
    flag: &str,
    given: Option<T>,
    saved: Option<&str>,
    default: impl FnOnce() -> T,
) -> Result<T>
where
    T: FromStr + PartialEq + std::fmt::Display,
    T::Err: std::fmt::Display,
{
    match saved {
        None => Ok(given.unwrap_or_else(default)),
        Some(s) => {
            let saved: T = s
                .parse()
                .map_err(|e| anyhow::anyhow!("the state's {flag} setting: {e}"))?;
            match given {
                Some(g) if g != saved => bail!(
                    "{flag} {g} differs from the resumed state's {saved} (a resumed render keeps its settings)"
                ),
                _ => Ok(saved),
            }
        }
    }
}

/// Refuses what a render's flags get wrong on their own, before any file is read: a time
/// or target that is not positive, `--state-every` without a state, an output of no known
/// format, and (for a render that is not resumed, whose settings come from its flags
/// alone) every combination that [`choose`] and [`plan`] refuse. A resumed render's flags
/// are checked against its state when the state is read.
pub(super) fn check_flags(args: &RenderArgs) -> Result<()> {
    for (flag, v) in [("--time", args.time), ("--state-every", args.state_every)] {
        if let Some(t) = v
            && !(t.is_finite() && t > 0.0)
        {
            bail!("{flag} must be a positive number of seconds, got {t}");
        }
    }
    if let Some(e) = args.target_error
        && !(e.is_finite() && e > 0.0)
    {
        bail!("--target-error must be a positive relative error (e.g. 0.01 for 1 %), got {e}");
    }
    if let Some(t) = args.adaptive
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--adaptive must be a positive relative error (e.g. 0.02 for 2 %), got {t}");
    }
    if args.shard.is_some() && args.resume.is_some() && args.adaptive.is_none() {
        bail!(
            "--shard with --resume renders a round of an adaptive render (give the state's --adaptive T); a uniform render's shards start from the scene"
        );
    }
    if args.state_every.is_some() && args.state.is_none() && args.resume.is_none() {
        bail!("--state-every needs --state FILE (or --resume STATE)");
    }
    for o in &args.outputs {
        Format::from_path(o)?;
    }
    if args.resume.is_none() {
        let chosen = choose(args, None)?;
        let surface = chosen.layers.needs_surface() || args.denoise;
        plan(
            args,
            None,
            1,
            1,
            surface,
            chosen.error_groups,
            chosen.adaptive,
        )?;
    }
    Ok(())
}

/// What the state header says about the backend: its name and, for Embree, what may
/// change its rounding (version, instruction set, CPU features).
pub(super) fn backend_info(kind: BackendKind, isa: Option<Isa>) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("backend".into(), kind.name().into());
    if kind == BackendKind::Embree {
        m.insert("embree".into(), accel::embree::version());
        match isa {
            Some(i) => {
                m.insert("isa".into(), i.name().into());
            }
            None => {
                m.insert("isa".into(), UNPINNED.into());
                m.insert("cpu".into(), accel::embree::cpu_features());
            }
        }
    }
    m
}

/// How a state names an unpinned instruction set.
const UNPINNED: &str = "unpinned";

/// The scene as a state header names it: its absolute path (so a resume from another
/// folder finds it), or `bundled`.
pub(super) fn scene_name(path: Option<&Path>) -> String {
    path.map_or_else(
        || BUNDLED.to_string(),
        |p| {
            std::fs::canonicalize(p)
                .unwrap_or_else(|_| p.to_path_buf())
                .display()
                .to_string()
        },
    )
}

/// How a state names the bundled scene.
pub(super) const BUNDLED: &str = "bundled";

/// The image-changing settings of a render.
pub(super) struct Chosen {
    pub strategy: Strategy,
    pub sampler: SamplerKind,
    pub roulette: Roulette,
    pub rr_depth: u32,
    pub max_depth: Option<u32>,
    pub microfacet: Microfacet,
    pub path_loop: PathLoop,
    pub backend: BackendKind,
    pub isa: Option<Isa>,
    pub seed: u64,
    pub layers: LayerSet,
    pub error_groups: ErrorGroups,
    pub adaptive: Option<AdaptiveRule>,
}

/// The flag that asks for an error estimate, if any: `--error-estimate`, or what implies
/// it (`--target-error`, the variance layer).
fn estimate_asked_by(args: &RenderArgs, layers: LayerSet) -> Option<&'static str> {
    if args.adaptive.is_some() {
        Some("--adaptive")
    } else if args.target_error.is_some() {
        Some("--target-error")
    } else if layers.contains(Layer::Variance) {
        Some("--aov variance")
    } else if args.error_estimate {
        Some("--error-estimate")
    } else {
        None
    }
}

/// The error groups of a render: four where an estimate is asked for, else one; a
/// resumed render keeps its state's (`saved`, the header of `--resume`'s file), and asking a
/// one-group state for an estimate is an error naming the file.
fn choose_error_groups(
    args: &RenderArgs,
    layers: LayerSet,
    saved: Option<&StateHeader>,
) -> Result<ErrorGroups> {
    let asked = estimate_asked_by(args, layers);
    let Some(h) = saved else {
        return Ok(if asked.is_some() {
            ErrorGroups::Four
        } else {
            ErrorGroups::One
        });
    };
    let state = args
        .resume
        .as_deref()
        .map_or_else(|| "the resumed state".into(), |p| p.display().to_string());
    let groups = h
        .error_groups()
        .map_err(|e| anyhow::anyhow!("{state}: {e}"))?;
    if let Some(flag) = asked
        && !groups.estimate_error()
    {
        bail!(
            "{state}: rendered with one error group, so it has no error estimate for {flag} (a resumed render keeps its error groups: start the render with --error-estimate)"
        );
    }
    Ok(groups)
}

/// The flags' settings, or those of the state being resumed (`saved`).
pub(super) fn choose(args: &RenderArgs, saved: Option<&StateHeader>) -> Result<Chosen> {
    let setting = |k: &str| saved.and_then(|h| h.settings.get(k).map(String::as_str));
    let strategy = pick(
        "--integrator",
        args.integrator,
        setting("integrator"),
        || Strategy::Mis,
    )?;
    let sampler = pick(
        "--sampler",
        args.sampler,
        setting("sampler"),
        SamplerKind::default,
    )?;
    let roulette = pick("--rr", args.roulette, setting("roulette"), || {
        Roulette::default_for(strategy)
    })?;
    if args.rr_depth.is_some() && roulette != Roulette::Throughput {
        bail!(
            "--rr-depth applies to throughput roulette only (this render uses {roulette} roulette)"
        );
    }
    let microfacet = pick(
        "--microfacet",
        args.microfacet,
        setting("microfacet"),
        Microfacet::default,
    )?;
    // A state without the setting was rendered by the scalar loop, the only one then.
    let saved_loop = setting("loop").or(saved.map(|_| "scalar"));
    let path_loop = pick("--loop", args.path_loop, saved_loop, PathLoop::default)?;
    let rr_depth = pick("--rr-depth", args.rr_depth, setting("rr_depth"), || {
        THROUGHPUT_RR_START
    })?;
    // A state without the setting was rendered without a limit.
    let max_depth = match saved {
        None => args.max_depth,
        Some(_) => {
            let saved_depth = setting("max_depth")
                .map(|s| {
                    s.parse::<u32>()
                        .map_err(|e| anyhow::anyhow!("the state's --max-depth setting: {e}"))
                })
                .transpose()?;
            let show = |d: Option<u32>| d.map_or("unlimited".to_string(), |d| d.to_string());
            match args.max_depth {
                Some(given) if Some(given) != saved_depth => bail!(
                    "--max-depth {given} differs from the resumed state's {} (a resumed render keeps its settings)",
                    show(saved_depth)
                ),
                _ => saved_depth,
            }
        }
    };
    let backend_kind = pick(
        "--backend",
        args.backend,
        saved.and_then(|h| h.backend.get("backend").map(String::as_str)),
        || BackendKind::Embree,
    )?;
    let saved_isa = saved.and_then(|h| h.backend.get("isa").cloned());
    let isa = match (args.isa, saved_isa.as_deref()) {
        (given, None) => given,
        (None, Some(UNPINNED)) => None,
        (Some(i), Some(UNPINNED)) => {
            bail!("--isa {i} differs from the resumed state's unpinned instruction set")
        }
        (given, Some(s)) => Some(pick("--isa", given, Some(s), || Isa::Sse2)?),
    };
    if isa.is_some() && backend_kind != BackendKind::Embree {
        bail!("--isa pins Embree's instruction set; this render uses the {backend_kind} backend");
    }
    let seed_text = saved.map(|h| h.seed.to_string());
    let seed = pick("--seed", args.seed, seed_text.as_deref(), || 0)?;
    let layers = pick("--aov", args.layers, setting("layers"), || LayerSet::NONE)?;
    // The adaptive setting first: a uniform state asked for it has the wrong groups too,
    // but the setting is what the user got wrong.
    let adaptive = choose_adaptive(args, saved)?;
    let error_groups = choose_error_groups(args, layers, saved)?;

    Ok(Chosen {
        strategy,
        sampler,
        roulette,
        rr_depth,
        max_depth,
        microfacet,
        path_loop,
        backend: backend_kind,
        isa,
        seed,
        layers,
        error_groups,
        adaptive,
    })
}

/// The adaptive rule of the flags, or the resumed state's (which the flags must match).
fn choose_adaptive(args: &RenderArgs, saved: Option<&StateHeader>) -> Result<Option<AdaptiveRule>> {
    let Some(h) = saved else {
        return Ok(args
            .adaptive
            .map(|t| AdaptiveRule::new(t, args.adaptive_min)));
    };
    let state = args
        .resume
        .as_deref()
        .map_or_else(|| "the resumed state".into(), |p| p.display().to_string());
    let rule = AdaptiveRule::from_settings(|k| h.settings.get(k).cloned())
        .map_err(|e| anyhow::anyhow!("{state}: {e}"))?;
    match (rule, args.adaptive) {
        (None, Some(t)) => bail!(
            "--adaptive {t}: {state} was rendered without adaptive sampling (a resumed render keeps its settings)"
        ),
        (Some(r), Some(t)) if t != r.threshold => bail!(
            "--adaptive {t} differs from the resumed state's {} (a resumed render keeps its settings)",
            r.threshold
        ),
        (Some(r), _)
            if args.adaptive_min.is_some_and(|m| {
                AdaptiveRule::new(r.threshold, Some(m)).min_passes != r.min_passes
            }) =>
        {
            bail!(
                "--adaptive-min {} differs from the resumed state's {} (a resumed render keeps its settings)",
                args.adaptive_min.unwrap_or_default(),
                r.min_passes
            )
        }
        (rule, _) => Ok(rule),
    }
}

/// Which passes a render covers.
pub(super) struct Plan {
    /// The film to render into (a resumed state's, or a new one).
    pub film: Film,
    /// The first pass to render.
    pub first: u32,
    /// The passes asked for; `None` while a `--time`-only render has no end.
    pub target: Option<Range<u32>>,
    /// Passes of the whole render.
    pub total: u32,
    /// Set when a round of an adaptive render is asked for and the render is complete:
    /// why (nothing is rendered or written).
    pub complete: Option<String>,
    /// A shard of an adaptive render: the round it is part of.
    pub round: Option<Range<u32>>,
}

/// The pass plan of `args`, continuing `resumed` if given, for a `width × height` film
/// of `groups` (recording the surface layers if `surface`).
pub(super) fn plan(
    args: &RenderArgs,
    resumed: Option<StateReader>,
    width: usize,
    height: usize,
    surface: bool,
    groups: ErrorGroups,
    adaptive: Option<AdaptiveRule>,
) -> Result<Plan> {
    if adaptive.is_some() && args.passes.is_some() {
        bail!(
            "--passes splits a uniform render; an adaptive render is split in rounds with --shard (docs/adaptive.md)"
        );
    }
    // --time and --target-error end a render without a pass count.
    let open_ended = args.time.is_some() || args.target_error.is_some();
    let mut round = None;
    // Which passes: (first pass to render, target range, total) — target `None` while a
    // --time-only render has no end.
    let (film, first, target, total) = match resumed {
        Some(r) => {
            let h = r.header().clone();
            let held = r.passes().ranges().to_vec();
            let start = h.target[0];
            let end_held = match held.as_slice() {
                [] => start,
                [one] if one.start == start => one.end,
                _ => bail!(
                    "{}: holds passes {} — not one range from the start of its target {}..{}; merge it instead",
                    r.path().display(),
                    r.passes(),
                    h.target[0],
                    h.target[1]
                ),
            };
            let whole = h.target == [0, h.total_passes];
            if !whole && args.target_error.is_some() {
                bail!(
                    "--target-error: {} holds part of a render (passes {}..{} of {}), which has no error of its own to stop on",
                    r.path().display(),
                    h.target[0],
                    h.target[1],
                    h.total_passes
                );
            }
            let (target, total) = match args.spp {
                // A whole render resumed with only --time goes on until the time is up.
                None if whole && open_ended => (None, 0),
                None => (Some(h.target_range()), h.total_passes),
                Some(n) if whole => {
                    if n < end_held {
                        bail!("--spp {n}: the state already holds {end_held} passes");
                    }
                    (Some(0..n), n)
                }
                Some(_) => bail!(
                    "--spp changes the length of whole renders only; this state is passes {}..{} of {}",
                    h.target[0],
                    h.target[1],
                    h.total_passes
                ),
            };
            match (args.shard, adaptive) {
                (Some(spec), Some(rule)) => {
                    let path = r.path().to_path_buf();
                    if !whole {
                        bail!(
                            "{}: --shard of the next round needs the merged state of the rounds so far; this is passes {}..{} of {} (merge the round's shards first)",
                            path.display(),
                            h.target[0],
                            h.target[1],
                            h.total_passes
                        );
                    }
                    let total = target.as_ref().map_or(h.total_passes, |t| t.end);
                    let mut base = r.into_film()?;
                    let b = end_held;
                    if rule.is_boundary(b) {
                        base.adaptive_stop(&rule, b);
                    }
                    if b >= total || base.active_count() == 0 {
                        return Ok(Plan {
                            film: base,
                            first: b,
                            target: None,
                            total,
                            complete: Some(if b >= total {
                                format!("all {total} passes are rendered")
                            } else {
                                format!("no pixel is active after pass {b}")
                            }),
                            round: None,
                        });
                    }
                    let end = rule.next_boundary(b).min(total);
                    let (i, k) = resolve_shard(spec, args.shard_count, |v| std::env::var(v).ok())?;
                    let part = shard_range(i, k, end - b)?;
                    let range = b + part.start..b + part.end;
                    round = Some(b..end);
                    (base.empty_with_stops(), range.start, Some(range), total)
                }
                _ => (r.into_film()?, end_held, target, total),
            }
        }
        None => {
            let film = Film::with_layout(width, height, surface, groups);
            if let Some(r) = &args.passes {
                let total = args.spp.unwrap_or(r.end);
                if r.end > total {
                    bail!(
                        "--passes {}..{} goes past the render's {total} passes (--spp)",
                        r.start,
                        r.end
                    );
                }
                (film, r.start, Some(r.clone()), total)
            } else if let Some(spec) = args.shard {
                let total = args.spp.unwrap_or(DEFAULT_SPP);
                let (i, k) = resolve_shard(spec, args.shard_count, |v| std::env::var(v).ok())?;
                // An adaptive render's first round is its minimum passes.
                let first_round = adaptive.map_or(total, |a| a.min_passes.min(total));
                if adaptive.is_some() {
                    round = Some(0..first_round);
                }
                let r = shard_range(i, k, first_round)?;
                (film, r.start, Some(r), total)
            } else {
                match (args.spp, args.time) {
                    (Some(n), _) => (film, 0, Some(0..n), n),
                    (None, _) if open_ended => (film, 0, None, 0),
                    (None, _) => (film, 0, Some(0..DEFAULT_SPP), DEFAULT_SPP),
                }
            }
        }
    };

    Ok(Plan {
        film,
        first,
        target,
        total,
        complete: None,
        round,
    })
}
