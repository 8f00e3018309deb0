//! The convergence plot: RMSE against spp on log-log axes, one line per config, drawn
//! with plotters into an RGB buffer and written as a PNG (temporary file + rename, like
//! the film's images).
//!
//! Text is drawn with DejaVu Sans, embedded through the `dejavu` crate and rasterised by
//! `ab_glyph`, so the plot needs no system fonts.

use super::analysis::{Curve, MONTE_CARLO_SLOPE};
use anyhow::{Context, Result, anyhow};
use image::{ExtendedColorType, ImageEncoder};
use plotters::prelude::*;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (1000, 700);

/// What the plot shows besides the curves.
#[derive(Clone, Debug)]
pub struct PlotLabels {
    /// The title line.
    pub title: String,
    /// The baseline's final error, drawn as a horizontal guide (`None`: no guide).
    pub target: Option<(f64, String)>,
}

/// Line colours by position in the list of curves (cycling after ten): the default list
/// draws implicit red, explicit blue, MIS with independent samples green and the render
/// default orange.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (214, 39, 40),
    (31, 119, 180),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped by the crate; a failure would only
        // leave the text out (plotters then reports a font error when drawing).
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Draws `curves` and writes the PNG to `path`.
pub fn write_plot(curves: &[Curve], labels: &PlotLabels, path: &Path) -> Result<()> {
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(curves, labels, &mut buf).map_err(|e| anyhow!("drawing the plot: {e}"))?;
    write_png(&buf, w, h, path).with_context(|| format!("writing the plot {}", path.display()))
}

/// The axis ranges: spp from 1 to the largest count, RMSE over all points, padded.
fn ranges(curves: &[Curve]) -> ((f64, f64), (f64, f64)) {
    let max_spp = curves.iter().map(Curve::max_spp).max().unwrap_or(1).max(1);
    let rmses = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.rmse))
        .filter(|r| *r > 0.0 && r.is_finite());
    let (lo, hi) = rmses.fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
        (lo.min(r), hi.max(r))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo, hi)
    } else {
        (1e-3, 1.0)
    };
    ((0.8, f64::from(max_spp) * 1.25), (lo / 1.5, hi * 1.5))
}

/// Powers of two in `[lo, hi]`: the spp axis' ticks.
fn powers_of_two(lo: f64, hi: f64) -> Vec<f64> {
    std::iter::successors(Some(1.0f64), |v| Some(v * 2.0))
        .take_while(|&v| v <= hi)
        .filter(|&v| v >= lo)
        .collect()
}

/// 1, 2, 5 × 10^k in `[lo, hi]`: the RMSE axis' ticks.
fn one_two_five(lo: f64, hi: f64) -> Vec<f64> {
    let mut v = Vec::new();
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return v;
    }
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * decade;
            if (lo..=hi).contains(&t) {
                v.push(t);
            }
        }
        decade *= 10.0;
    }
    v
}

/// A 1-2-5 tick value in plain decimals (`0.005`, `0.2`, `1`), or `1e-5` style below 1e-4.
fn format_sig(v: f64) -> String {
    if v >= 1e-4 {
        let decimals = (-v.log10()).ceil().max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.0e}")
    }
}

fn draw(
    curves: &[Curve],
    labels: &PlotLabels,
    buf: &mut [u8],
) -> Result<(), Box<dyn std::error::Error>> {
    register_fonts();
    let root = BitMapBackend::with_buffer(buf, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let ((x0, x1), (y0, y1)) = ranges(curves);
    let mut chart = ChartBuilder::on(&root)
        .caption(&labels.title, ("sans-serif", 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(
            LogCoord::from((x0..x1).log_scale()).with_key_points(powers_of_two(x0, x1)),
            LogCoord::from((y0..y1).log_scale()).with_key_points(one_two_five(y0, y1)),
        )?;
    chart
        .configure_mesh()
        .x_desc("passes (samples per pixel)")
        .y_desc("RMSE against the reference")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format_sig(*v))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()?;

    // A guide with the Monte Carlo slope, through the top of the first curve's first point.
    if let Some(p) = curves
        .iter()
        .filter_map(|c| c.points.first())
        .max_by(|a, b| a.rmse.total_cmp(&b.rmse))
    {
        let at = |spp: f64| p.rmse * (spp / f64::from(p.spp)).powf(MONTE_CARLO_SLOPE);
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(DashedLineSeries::new(
                [(1.0, at(1.0)), (x1 / 1.25, at(x1 / 1.25))],
                6,
                6,
                grey.stroke_width(1),
            ))?
            .label("slope −1/2 (RMSE ∝ 1/√spp)")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], grey.stroke_width(1)));
    }
    if let Some((t, text)) = &labels.target {
        let grey = RGBColor(110, 110, 110);
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, *t), (x1, *t)],
                3,
                4,
                grey.stroke_width(1),
            ))?
            .label(text.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], grey.stroke_width(1)));
    }
    for (i, c) in curves.iter().enumerate() {
        let col = color(i);
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|p| p.rmse > 0.0)
            .map(|p| (f64::from(p.spp), p.rmse))
            .collect();
        let slope = c
            .log_log_slope()
            .map_or(String::new(), |s| format!(", slope {s:.2}"));
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))?
            .label(format!(
                "{}: {:.1} ms/pass{slope}",
                c.config,
                c.seconds_per_pass() * 1e3
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], col.stroke_width(3)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Encodes an RGB8 buffer as PNG into a temporary file beside `path`, then renames it over
/// `path`, so a crash mid-write never leaves a truncated plot.
fn write_png(buf: &[u8], w: u32, h: u32, path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".pathlight-").suffix(".tmp");
    // Readable by others once renamed (subject to the umask), like the film's images.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder
        .tempfile_in(&dir)
        .with_context(|| format!("cannot create a file in {}", dir.display()))?;
    {
        let mut out = BufWriter::new(tmp.as_file_mut());
        image::codecs::png::PngEncoder::new(&mut out).write_image(
            buf,
            w,
            h,
            ExtendedColorType::Rgb8,
        )?;
        out.flush()?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks() {
        assert_eq!(powers_of_two(0.8, 20.0), vec![1.0, 2.0, 4.0, 8.0, 16.0]);
        assert_eq!(
            one_two_five(0.004, 0.3),
            vec![0.005, 0.01, 0.02, 0.05, 0.1, 0.2]
        );
        let labels: Vec<String> = [0.005, 0.02, 0.5, 1.0, 2e-5].map(format_sig).to_vec();
        assert_eq!(labels, ["0.005", "0.02", "0.5", "1", "2e-5"]);
    }
}
