//! The printed report of a convergence study and the plot's labels.

use super::analysis::{EqualQuality, checkpoints};
use super::plot::PlotLabels;
use super::{ReferenceSource, Study};
use crate::integrator::Strategy;
use std::fmt::Write;

/// Above this ratio of the reference's estimated RMSE to the smallest RMSE measured, the
/// report warns: the reference then inflates that error by more than
/// 1/√(1 − 0.5²) − 1 ≈ 15 %.
pub const REFERENCE_NOISE_WARNING: f64 = 0.5;

/// The chapter's pairs of comparable pass counts: (explicit spp, implicit spp).
pub const CHAPTER_PAIRS: [(u32, u32); 2] = [(16, 32), (256, 4096)];

/// The report: the RMSE table, pass times, equal-quality ratios, the chapter's
/// comparisons and the reference's own noise.
pub fn format_report(study: &Study) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = write_report(study, &mut s);
    s
}

fn write_report(st: &Study, s: &mut String) -> std::fmt::Result {
    let n = st.max_spp;
    writeln!(
        s,
        "convergence study: {}x{}, {} passes per strategy",
        st.width, st.height, n
    )?;
    match &st.reference {
        ReferenceSource::File { path, spp } => {
            let held = spp.map_or(String::new(), |r| format!(" ({r} passes of mis)"));
            writeln!(s, "reference: {}{held}", path.display())?;
        }
        ReferenceSource::Rendered { spp, seed, seconds } => writeln!(
            s,
            "reference: rendered with mis at {spp} passes (seed {seed:#x}) in {} s",
            secs(*seconds)
        )?,
    }
    writeln!(s)?;
    write!(s, "{:>8}", "spp")?;
    for c in &st.curves {
        write!(s, "  {:>12}", format!("{} RMSE", c.strategy))?;
    }
    writeln!(s)?;
    for spp in checkpoints(n) {
        write!(s, "{spp:>8}")?;
        for c in &st.curves {
            match c.rmse_at(spp) {
                Some(r) => write!(s, "  {r:>12.6}")?,
                None => write!(s, "  {:>12}", "-")?,
            }
        }
        writeln!(s)?;
    }
    write!(s, "{:>8}", "ms/pass")?;
    for c in &st.curves {
        write!(s, "  {:>12.2}", c.seconds_per_pass() * 1e3)?;
    }
    writeln!(s)?;
    write!(s, "{:>8}", "slope")?;
    for c in &st.curves {
        match c.log_log_slope() {
            Some(k) => write!(s, "  {k:>12.3}")?,
            None => write!(s, "  {:>12}", "-")?,
        }
    }
    writeln!(s, "   (log-log fit; −0.5 is 1/√spp)")?;

    if let Some(base) = st.curve(st.baseline)
        && let Some(target) = base.rmse_at(n)
    {
        writeln!(s)?;
        writeln!(
            s,
            "equal quality: passes and seconds to reach {}@{n}'s RMSE {target:.6} ({} s)",
            st.baseline,
            secs(base.points.last().map_or(0.0, |p| p.seconds))
        )?;
        for e in &st.equal_quality {
            if e.strategy != st.baseline {
                writeln!(s, "  {}", equal_line(e, st.baseline, n))?;
            }
        }
    }

    let chapter: Vec<(u32, u32)> = CHAPTER_PAIRS.into_iter().filter(|&(_, i)| i <= n).collect();
    if let (Some(exp), Some(imp)) = (st.curve(Strategy::Explicit), st.curve(Strategy::Implicit))
        && !chapter.is_empty()
    {
        writeln!(s)?;
        writeln!(
            s,
            "the chapter's comparisons (it calls each pair comparable in quality):"
        )?;
        for (e, i) in chapter {
            let (Some(re), Some(ri)) = (exp.rmse_at(e), imp.rmse_at(i)) else {
                continue;
            };
            write!(
                s,
                "  explicit@{e} RMSE {re:.6}  vs  implicit@{i} RMSE {ri:.6}  (explicit/implicit = {:.2})",
                re / ri
            )?;
            if let Some(rm) = st.curve(Strategy::Mis).and_then(|m| m.rmse_at(e)) {
                write!(s, ";  mis@{e} RMSE {rm:.6}")?;
            }
            writeln!(s)?;
        }
    }

    writeln!(s)?;
    write_reference_noise(st, s)?;
    writeln!(s, "plot: {}", st.plot.display())
}

fn equal_line(e: &EqualQuality, baseline: Strategy, n: u32) -> String {
    let mark = if e.reach.extrapolated {
        " (extrapolated with slope −1/2 beyond the measured passes)"
    } else {
        ""
    };
    format!(
        "{} reaches {baseline}@{n}'s error at ~{:.1} passes (N/M = {:.1}×), in ~{} s (time ratio {:.1}×){mark}",
        e.strategy,
        e.reach.spp,
        e.pass_ratio,
        secs(e.seconds),
        e.time_ratio
    )
}

/// Seconds with three significant digits for short times.
fn secs(t: f64) -> String {
    if t < 10.0 {
        format!("{t:.2}")
    } else {
        format!("{t:.1}")
    }
}

fn write_reference_noise(st: &Study, s: &mut String) -> std::fmt::Result {
    let smallest = st
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(move |p| (p.rmse, c.strategy, p.spp)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    match (st.reference_rmse, smallest) {
        (Some(r), Some((m, strat, spp))) => {
            let f = r / m;
            writeln!(
                s,
                "reference noise: its own RMSE ≈ {r:.6} (from mis@{}, scaled by √(N/(N+R))); \
                 {:.0}% of the smallest RMSE measured ({m:.6}, {strat}@{spp}), adding ~{:.0}% to it in quadrature",
                st.max_spp,
                100.0 * f,
                100.0 * ((1.0 / (1.0 - (f * f).min(0.999))).sqrt() - 1.0)
            )?;
            if f > REFERENCE_NOISE_WARNING {
                writeln!(
                    s,
                    "warning: the reference's noise is a large part of the smallest errors; \
                     use a reference with more passes"
                )?;
            }
        }
        _ => writeln!(
            s,
            "reference noise: not estimated (needs a mis curve and the reference's passes of mis: --reference-spp)"
        )?,
    }
    Ok(())
}

/// Title and target guide for the plot.
pub fn plot_labels(st: &Study) -> PlotLabels {
    let reference = match &st.reference {
        ReferenceSource::File { spp: Some(r), .. } => format!("reference: mis, {r} spp"),
        ReferenceSource::File { spp: None, .. } => "reference: file".to_string(),
        ReferenceSource::Rendered { spp, .. } => format!("reference: mis, {spp} spp"),
    };
    let target = st
        .curve(st.baseline)
        .and_then(|c| c.rmse_at(st.max_spp))
        .map(|t| (t, format!("{}@{}'s RMSE", st.baseline, st.max_spp)));
    PlotLabels {
        title: format!("RMSE vs passes, {}x{} ({reference})", st.width, st.height),
        target,
    }
}
