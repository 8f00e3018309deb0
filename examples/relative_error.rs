//! The relative error adaptive sampling is judged by (issue 25, docs/adaptive.md):
//! `cargo run --release --example relative_error -- REFERENCE IMAGE...` prints, per image,
//! `sqrt(mean((a − r)² / (r² + 0.01)))` over pixels and channels against the reference,
//! and the RMSE. With `--variance VAR` (the reference's `variance` layer, e.g.
//! `ref.variance.hdr` of `--aov variance`), the reference's own share,
//! `mean(v / (r² + 0.01))`, is taken out of the relative error's square.

use pathlight::film::{Image, read_image, rmse};

fn relative_error(a: &Image, r: &Image, own: f64) -> f64 {
    let mut sum = 0.0;
    for (p, q) in a.data.iter().zip(&r.data) {
        for c in 0..3 {
            let (x, y) = (f64::from(p[c]), f64::from(q[c]));
            sum += (x - y).powi(2) / (y * y + 0.01);
        }
    }
    (sum / (3 * a.data.len()) as f64 - own).max(0.0).sqrt()
}

/// The reference's own relative squared error, from its variance layer.
fn own_share(r: &Image, v: &Image) -> f64 {
    let mut sum = 0.0;
    for (q, w) in r.data.iter().zip(&v.data) {
        for c in 0..3 {
            let y = f64::from(q[c]);
            sum += f64::from(w[c]) / (y * y + 0.01);
        }
    }
    sum / (3 * r.data.len()) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let variance = match args.iter().position(|a| a == "--variance") {
        Some(i) if i + 1 < args.len() => Some(args.drain(i..i + 2).nth(1).unwrap()),
        Some(_) => return Err("--variance needs a file".into()),
        None => None,
    };
    let [reference, images @ ..] = args.as_slice() else {
        return Err("usage: relative_error [--variance VAR] REFERENCE IMAGE...".into());
    };
    let r = read_image(reference.as_ref())?;
    let own = match &variance {
        Some(v) => own_share(&r, &read_image(v.as_ref())?),
        None => 0.0,
    };
    if variance.is_some() {
        println!("reference's own relative error {:.5}", own.sqrt());
    }
    for path in images {
        let a = read_image(path.as_ref())?;
        if (a.width, a.height) != (r.width, r.height) {
            return Err(format!("{path}: not the reference's size").into());
        }
        println!(
            "{path}  relative error {:.5}  RMSE {:.5}",
            relative_error(&a, &r, own),
            rmse(&a, &r)
        );
    }
    Ok(())
}
