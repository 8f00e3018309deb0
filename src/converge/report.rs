//! The printed report of a convergence study and the plot's labels.

use super::analysis::{Efficiency, EqualQuality, checkpoints};
use super::config::Config;
use super::plot::PlotLabels;
use super::{ReferenceSource, Study, significant};
use std::fmt::Write;

/// Above this ratio of the reference's estimated RMSE to the smallest RMSE measured, the
/// report warns: the reference then inflates that error by more than
/// 1/√(1 − 0.5²) − 1 ≈ 15 %.
pub const REFERENCE_NOISE_WARNING: f64 = 0.5;

/// The chapter's pairs of comparable pass counts: (explicit spp, implicit spp).
pub const CHAPTER_PAIRS: [(u32, u32); 2] = [(16, 32), (256, 4096)];

/// Pass counts below N whose RMSE the efficiency table also shows, when measured.
pub const EFFICIENCY_EXTRA_SPP: [u32; 3] = [16, 64, 256];

/// The report: the RMSE table, pass times and slopes, the efficiency table at N, the
/// equal-quality ratios, the chapter's comparisons and the reference's own noise.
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
        "convergence study: {}x{}, {} passes per config",
        st.width, st.height, n
    )?;
    match &st.reference {
        ReferenceSource::File { path, rmse } => {
            let held = rmse.map_or(String::new(), |r| {
                format!(
                    " (its own RMSE {}, from --reference-rmse)",
                    significant(r, 4)
                )
            });
            writeln!(s, "reference: {}{held}", path.display())?;
        }
        ReferenceSource::Rendered {
            config,
            spp_per_half,
            seeds,
            seconds,
            rmse,
            saved,
        } => {
            writeln!(
                s,
                "reference: rendered with {config}, the average of two halves of {spp_per_half} passes \
                 (seeds {:#x}, {:#x}) in {} s; its own RMSE ≈ {} (RMSE between the halves / 2)",
                seeds[0],
                seeds[1],
                secs(*seconds),
                significant(*rmse, 4)
            )?;
            if let Some(p) = saved {
                writeln!(
                    s,
                    "reference written to {} (reuse it with --reference {} --reference-rmse {})",
                    p.display(),
                    p.display(),
                    significant(*rmse, 4)
                )?;
            }
        }
    }
    writeln!(s)?;
    write_rmse_table(st, s)?;
    writeln!(s)?;
    write_efficiency_table(st, s)?;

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
            if e.config != st.baseline {
                writeln!(s, "  {}", equal_line(e, st.baseline, n))?;
            }
        }
    }

    write_chapter_pairs(st, s)?;
    writeln!(s)?;
    write_reference_noise(st, s)?;
    writeln!(s, "plot: {}", st.plot.display())
}

/// RMSE per checkpoint, one column per config headed by its full label, then the time
/// per pass and the log-log slope.
fn write_rmse_table(st: &Study, s: &mut String) -> std::fmt::Result {
    let widths: Vec<usize> = st
        .curves
        .iter()
        .map(|c| c.config.to_string().chars().count().max(10))
        .collect();
    writeln!(s, "RMSE against the reference:")?;
    write!(s, "{:>8}", "spp")?;
    for (c, &w) in st.curves.iter().zip(&widths) {
        write!(s, "  {:>w$}", c.config)?;
    }
    writeln!(s)?;
    for spp in checkpoints(st.max_spp) {
        write!(s, "{spp:>8}")?;
        for (c, &w) in st.curves.iter().zip(&widths) {
            match c.rmse_at(spp) {
                Some(r) => write!(s, "  {r:>w$.6}")?,
                None => write!(s, "  {:>w$}", "-")?,
            }
        }
        writeln!(s)?;
    }
    write!(s, "{:>8}", "ms/pass")?;
    for (c, &w) in st.curves.iter().zip(&widths) {
        write!(s, "  {:>w$.2}", c.seconds_per_pass() * 1e3)?;
    }
    writeln!(s)?;
    write!(s, "{:>8}", "slope")?;
    for (c, &w) in st.curves.iter().zip(&widths) {
        match c.log_log_slope() {
            Some(k) => write!(s, "  {k:>w$.3}")?,
            None => write!(s, "  {:>w$}", "-")?,
        }
    }
    writeln!(s, "   (log-log fit; −0.5 is 1/√spp)")
}

/// At N: config | RMSE | RMSE−ref | seconds | efficiency | × first, then the RMSE at the
/// measured counts of [`EFFICIENCY_EXTRA_SPP`] below N.
fn write_efficiency_table(st: &Study, s: &mut String) -> std::fmt::Result {
    let n = st.max_spp;
    let rows = st.efficiency_at(n);
    let Some(first) = st.curves.first() else {
        return Ok(());
    };
    let extra: Vec<u32> = EFFICIENCY_EXTRA_SPP
        .into_iter()
        .filter(|&e| e < n && st.curves.iter().any(|c| c.rmse_at(e).is_some()))
        .collect();
    match st.reference_rmse {
        Some(r) => writeln!(
            s,
            "efficiency at N = {n}: 1/(RMSE_c² · seconds), RMSE_c = RMSE−ref = √(RMSE² − ref²), \
             ref = {} (the reference's own RMSE)",
            significant(r, 4)
        )?,
        None => writeln!(
            s,
            "efficiency at N = {n}: 1/(RMSE² · seconds); the reference's own RMSE is unknown, \
             so nothing is subtracted (give --reference-rmse)"
        )?,
    }
    let w = st
        .curves
        .iter()
        .map(|c| c.config.to_string().chars().count())
        .max()
        .unwrap_or(6)
        .max(6);
    write!(
        s,
        "  {:<w$}  {:>9}  {:>9}  {:>8}  {:>10}  {:>7}",
        "config", "RMSE", "RMSE−ref", "seconds", "efficiency", "× first"
    )?;
    for e in &extra {
        write!(s, "  {:>9}", format!("RMSE@{e}"))?;
    }
    writeln!(s)?;
    for row in &rows {
        write!(s, "  {}", efficiency_row(row, w))?;
        let curve = st.curve(row.config);
        for &e in &extra {
            match curve.and_then(|c| c.rmse_at(e)) {
                Some(r) => write!(s, "  {r:>9.6}")?,
                None => write!(s, "  {:>9}", "-")?,
            }
        }
        writeln!(s)?;
    }
    writeln!(s, "  (× first: efficiency / {}'s)", first.config)
}

fn efficiency_row(e: &Efficiency, w: usize) -> String {
    let rmse_c = e.rmse_c.map_or("-".to_string(), |r| format!("{r:.6}"));
    let eff = if e.efficiency.is_finite() {
        format!("{:.3e}", e.efficiency)
    } else {
        "inf".to_string()
    };
    let ratio = e.vs_first.map_or("-".to_string(), |r| format!("{r:.2}"));
    format!(
        "{:<w$}  {:>9.6}  {rmse_c:>9}  {:>8}  {eff:>10}  {ratio:>7}",
        e.config,
        e.rmse,
        secs(e.seconds)
    )
}

/// The chapter's pairs, when its implicit and explicit configs were both measured; the
/// other configs' RMSE at the explicit side's pass count beside them.
fn write_chapter_pairs(st: &Study, s: &mut String) -> std::fmt::Result {
    let n = st.max_spp;
    let chapter: Vec<(u32, u32)> = CHAPTER_PAIRS.into_iter().filter(|&(_, i)| i <= n).collect();
    let (Some(exp), Some(imp)) = (
        st.curve(Config::CHAPTER_EXPLICIT),
        st.curve(Config::CHAPTER_IMPLICIT),
    ) else {
        return Ok(());
    };
    if chapter.is_empty() {
        return Ok(());
    }
    writeln!(s)?;
    writeln!(
        s,
        "the chapter's comparisons (it calls each pair comparable in quality):"
    )?;
    for (e, i) in chapter {
        let (Some(re), Some(ri)) = (exp.rmse_at(e), imp.rmse_at(i)) else {
            continue;
        };
        writeln!(
            s,
            "  {}@{e} RMSE {re:.6}  vs  {}@{i} RMSE {ri:.6}  (explicit/implicit = {:.2})",
            exp.config,
            imp.config,
            re / ri
        )?;
        let others: Vec<String> = st
            .curves
            .iter()
            .filter(|c| c.config != exp.config && c.config != imp.config)
            .filter_map(|c| {
                c.rmse_at(e)
                    .map(|r| format!("{}@{e} RMSE {r:.6}", c.config))
            })
            .collect();
        if !others.is_empty() {
            writeln!(s, "    beside them: {}", others.join(";  "))?;
        }
    }
    Ok(())
}

fn equal_line(e: &EqualQuality, baseline: Config, n: u32) -> String {
    let mark = if e.reach.extrapolated {
        " (extrapolated with slope −1/2 beyond the measured passes)"
    } else {
        ""
    };
    format!(
        "{} reaches {baseline}@{n}'s error at ~{:.1} passes (N/M = {:.1}×), in ~{} s (time ratio {:.1}×){mark}",
        e.config,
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
        .flat_map(|c| c.points.iter().map(move |p| (p.rmse, c.config, p.spp)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let how = match &st.reference {
        ReferenceSource::File { .. } => "from --reference-rmse",
        ReferenceSource::Rendered { .. } => "RMSE between its two halves / 2",
    };
    match (st.reference_rmse, smallest) {
        (Some(r), Some((m, config, spp))) => {
            let f = r / m;
            writeln!(
                s,
                "reference noise: its own RMSE ≈ {} ({how}); {:.0}% of the smallest RMSE measured \
                 ({m:.6}, {config}@{spp}), adding ~{:.0}% to it in quadrature; subtracted in \
                 quadrature in RMSE−ref and the efficiencies",
                significant(r, 4),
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
            "reference noise: unknown, not subtracted (give the reference file's own RMSE with \
             --reference-rmse, e.g. as printed by --save-reference); the errors and efficiencies \
             include it"
        )?,
    }
    Ok(())
}

/// Title and target guide for the plot.
pub fn plot_labels(st: &Study) -> PlotLabels {
    let reference = match &st.reference {
        ReferenceSource::File { rmse: Some(r), .. } => {
            format!("reference: file, RMSE {}", significant(*r, 2))
        }
        ReferenceSource::File { rmse: None, .. } => "reference: file".to_string(),
        ReferenceSource::Rendered {
            config,
            spp_per_half,
            ..
        } => format!("reference: {config}, 2 × {spp_per_half} spp"),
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
