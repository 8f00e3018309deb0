//! The Open Image Denoise wrapper (`pathlight::denoise`, cargo feature `denoise`):
//! it removes Monte Carlo-like noise from a smooth image, its output is finite, and
//! malformed inputs are errors, not panics.
//!
//! Run with the library assembled by `scripts/oidn-env`:
//! `eval "$(scripts/oidn-env)"; cargo test --release --features denoise --test denoise`.
//! The timing report is an ignored test: add `-- --ignored --nocapture denoise_time`.
#![cfg(feature = "denoise")]

use pathlight::denoise::{DenoiseError, denoise};
use pathlight::film::{Image, rmse};
use rand_core::Rng;
use rand_pcg::Pcg32;

/// Passes each noisy pixel averages: every channel is the clean value times the mean
/// of `PASSES` independent Exp(1) variates, a non-negative estimator with mean 1 and
/// relative standard deviation σ = 1/√PASSES = 0.25 (the shape of a path tracer's
/// noise on a diffuse surface at 16 passes).
const PASSES: usize = 16;

/// A smooth HDR image: low-frequency waves in each channel, values in [0.15, 1.85].
fn clean(width: usize, height: usize) -> Image {
    let mut image = Image::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let u = x as f32 / width as f32;
            let v = y as f32 / height as f32;
            let tau = std::f32::consts::TAU;
            image.data[y * width + x] = [
                1.0 + 0.85 * (tau * u).sin() * (0.5 * tau * v).cos(),
                1.0 + 0.85 * (tau * (u + v)).cos(),
                0.6 + 0.45 * (1.5 * tau * v).sin(),
            ];
        }
    }
    image
}

/// `image` with the noise described at [`PASSES`], from a fixed seed.
fn noisy(image: &Image, seed: u64) -> Image {
    let mut rng = Pcg32::new(seed, 0xda3e_39cb_94b9_5bdb);
    let mut exp = || -(1.0 - rng.next_u32() as f64 / 4_294_967_296.0).ln();
    let data = image
        .data
        .iter()
        .map(|p| {
            p.map(|c| {
                let mean = (0..PASSES).map(|_| exp()).sum::<f64>() / PASSES as f64;
                (c as f64 * mean) as f32
            })
        })
        .collect();
    Image {
        width: image.width,
        height: image.height,
        data,
    }
}

fn filled(width: usize, height: usize, value: [f32; 3]) -> Image {
    Image {
        width,
        height,
        data: vec![value; width * height],
    }
}

/// The error of a call that must fail (without printing a whole image when it did not).
fn error(result: Result<Image, DenoiseError>) -> DenoiseError {
    match result {
        Ok(image) => panic!(
            "expected an error, got a {}x{} image",
            image.width, image.height
        ),
        Err(err) => err,
    }
}

fn finite(image: &Image) -> bool {
    image.data.iter().flatten().all(|c| c.is_finite())
}

/// A checkerboard albedo: 8-pixel squares of 0.15 and 0.85, sharp edges the noise hides.
fn checker(width: usize, height: usize) -> Image {
    let mut image = Image::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let a = if (x / 8 + y / 8) % 2 == 0 { 0.15 } else { 0.85 };
            image.data[y * width + x] = [a; 3];
        }
    }
    image
}

/// `clean(..)` lighting a checkerboard texture (the product, as on a diffuse surface).
fn textured(width: usize, height: usize) -> Image {
    let mut image = clean(width, height);
    for (p, a) in image.data.iter_mut().zip(checker(width, height).data) {
        *p = [p[0] * a[0], p[1] * a[1], p[2] * a[2]];
    }
    image
}

/// RMSE of the noisy image over RMSE of the denoised image, both against `reference`.
fn factor(reference: &Image, albedo: Option<&Image>, normal: Option<&Image>) -> f64 {
    let input = noisy(reference, 7);
    let output = denoise(&input, albedo, normal).expect("denoise");
    assert!(finite(&output), "the denoised image has non-finite values");
    let (before, after) = (rmse(&input, reference), rmse(&output, reference));
    eprintln!(
        "guides {}: RMSE {before:.4} -> {after:.4} ({:.2}x)",
        match (albedo, normal) {
            (None, _) => "none",
            (Some(_), None) => "albedo",
            (Some(_), Some(_)) => "albedo + normal",
        },
        before / after
    );
    before / after
}

#[test]
fn denoising_reduces_the_error_of_a_noisy_image() {
    // The noisy RMSE is 0.25 x the image's RMS value (relative σ = 1/√16): 0.257.
    // Measured with Open Image Denoise 2.5.1 on the CPU (AVX-512 kernels): 0.257 ->
    // 0.0417, 6.2x. Returning the input unchanged gives 1x; `hdr = false` gives 0.84x
    // (the filter clamps the values above 1).
    let f = factor(&clean(128, 96), None, None);
    assert!(f > 4.0, "the error fell only {f:.2}x (measured 6.2x)");
}

#[test]
fn guides_recover_texture_edges() {
    // A lit checkerboard of 8-pixel squares: without guides the filter cannot tell
    // the squares' edges from the noise and blurs them; the albedo guide shows them,
    // and with the normal too (flat here) the filter runs its albedo + normal model.
    // Measured (Open Image Denoise 2.5.1, CPU, AVX-512 kernels): RMSE 0.157 -> no
    // guides 0.135 (1.16x), albedo 0.096 (1.63x), albedo + normal 0.056 (2.80x). The
    // bounds are about halfway between 1x (a guide dropped) and the measured gain.
    let (width, height) = (128, 96);
    let reference = textured(width, height);
    let albedo = checker(width, height);
    let normal = filled(width, height, [0.0, 0.0, 1.0]);
    let unguided = factor(&reference, None, None);
    let with_albedo = factor(&reference, Some(&albedo), None);
    let with_both = factor(&reference, Some(&albedo), Some(&normal));
    assert!(unguided > 1.0, "{unguided}");
    assert!(
        with_albedo > 1.2 * unguided,
        "albedo guide: {with_albedo:.2}x, no guides {unguided:.2}x (measured 1.63x vs 1.16x)"
    );
    assert!(
        with_both > 1.7 * unguided,
        "albedo + normal guides: {with_both:.2}x, no guides {unguided:.2}x (measured 2.80x vs 1.16x)"
    );
}

#[test]
fn non_finite_input_gives_finite_output() {
    let mut input = noisy(&clean(64, 48), 11);
    input.data[5] = [f32::NAN; 3];
    input.data[100] = [f32::INFINITY, 1.0, f32::NEG_INFINITY];
    input.data[200] = [-1.0, 0.5, 0.5];
    let output = denoise(&input, None, None).expect("denoise");
    assert!(finite(&output), "non-finite values in the denoised image");
}

#[test]
fn malformed_inputs_are_errors() {
    let color = noisy(&clean(32, 24), 3);
    let albedo = filled(32, 24, [0.5; 3]);
    let normal = filled(32, 24, [0.0, 1.0, 0.0]);
    let small = filled(32, 23, [0.5; 3]);
    let wide = filled(33, 24, [0.0, 1.0, 0.0]);

    let err = error(denoise(&color, Some(&small), None));
    assert!(
        matches!(
            err,
            DenoiseError::SizeMismatch {
                layer: "albedo",
                width: 32,
                height: 23,
                image_width: 32,
                image_height: 24
            }
        ),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "the albedo guide is 32x23 but the image is 32x24"
    );
    let err = error(denoise(&color, Some(&albedo), Some(&wide)));
    assert!(
        matches!(
            err,
            DenoiseError::SizeMismatch {
                layer: "normal",
                width: 33,
                ..
            }
        ),
        "{err:?}"
    );
    let err = error(denoise(&color, None, Some(&normal)));
    assert!(matches!(err, DenoiseError::NormalWithoutAlbedo), "{err:?}");

    let mut short = albedo.clone();
    short.data.pop();
    let err = error(denoise(&color, Some(&short), None));
    assert!(
        matches!(
            err,
            DenoiseError::Malformed {
                layer: "albedo",
                pixels: 767,
                ..
            }
        ),
        "{err:?}"
    );
    let mut long = color.clone();
    long.data.push([0.0; 3]);
    let err = error(denoise(&long, None, None));
    assert!(
        matches!(err, DenoiseError::Malformed { layer: "color", .. }),
        "{err:?}"
    );
    let err = error(denoise(&Image::new(0, 5), None, None));
    assert!(
        matches!(
            err,
            DenoiseError::Empty {
                width: 0,
                height: 5
            }
        ),
        "{err:?}"
    );

    // The valid combinations of the same inputs succeed.
    denoise(&color, Some(&albedo), None).expect("albedo only");
    denoise(&color, Some(&albedo), Some(&normal)).expect("albedo and normal");
}

/// Wall-clock and process CPU time of one `denoise` call with both guides (device
/// creation included), best of 3, at the two sizes docs/denoising.md quotes (16x16 shows the
/// fixed cost). CPU time over the thread count is the wall time of an idle machine.
#[test]
#[ignore = "timing report, not a check"]
fn denoise_time() {
    for (width, height) in [(16, 16), (400, 300), (1920, 1080)] {
        let input = noisy(&clean(width, height), 1);
        let albedo = filled(width, height, [0.8; 3]);
        let normal = filled(width, height, [0.0, 0.0, 1.0]);
        let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..3 {
            let (start, start_cpu) = (std::time::Instant::now(), cpu_time::ProcessTime::now());
            let output = denoise(&input, Some(&albedo), Some(&normal)).expect("denoise");
            wall = wall.min(start.elapsed().as_secs_f64());
            cpu = cpu.min(start_cpu.elapsed().as_secs_f64());
            assert!(finite(&output));
        }
        eprintln!(
            "denoise {width}x{height} (albedo + normal): best wall {wall:.3} s, best CPU {cpu:.3} s, {} threads",
            std::thread::available_parallelism().map_or(0, |n| n.get())
        );
    }
}

/// The number after `label` in `text` (`"denoised 0.01828"` → 0.01828).
fn number_after(text: &str, label: &str) -> f64 {
    let at = text
        .find(label)
        .unwrap_or_else(|| panic!("{label:?} not in {text}"))
        + label.len();
    text[at..]
        .trim_start()
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn denoising_16_passes_of_the_bundled_scene_halves_the_error() {
    // 100×75, 16 passes (one error group), against the committed 4096-pass reference:
    // measured RMSE 0.0351 → 0.0169 (2.08×; seeds 0–2 give 2.00–2.08). Bypassing the
    // denoiser gives 1×.
    let d = tempfile::tempdir().unwrap();
    let reference = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/references/bundled-100x75-4096.exr"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "denoise-compare",
            "--spp",
            "16",
            "--reference",
            reference,
            "-o",
            "strip.png",
        ])
        .current_dir(d.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (noisy, clean) = (
        number_after(&text, "RMSE noisy"),
        number_after(&text, "denoised"),
    );
    assert!(
        noisy / clean >= 2.0,
        "noisy {noisy} vs denoised {clean}: {text}"
    );
    let strip = pathlight::film::read_image(&d.path().join("strip.png")).unwrap();
    assert_eq!((strip.width, strip.height), (3 * 100 + 2 * 4, 75));
}

#[test]
fn render_denoise_writes_the_denoised_image_beside_each_output() {
    let d = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render",
            "--width",
            "40",
            "--height",
            "30",
            "--spp",
            "4",
            "--denoise",
        ])
        .args(["-o", "a.exr", "-o", "b.png", "--stats", "s.json"])
        .current_dir(d.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    for f in ["a.exr", "a.denoised.exr", "b.png", "b.denoised.png"] {
        assert!(d.path().join(f).is_file(), "{f}: {err}");
    }
    // No layer was asked for: the EXR holds the image alone.
    assert!(!d.path().join("b.albedo.png").exists());
    let noisy = pathlight::film::read_image(&d.path().join("a.exr")).unwrap();
    let clean = pathlight::film::read_image(&d.path().join("a.denoised.exr")).unwrap();
    assert_ne!(noisy, clean);
    let stats = std::fs::read_to_string(d.path().join("s.json")).unwrap();
    assert!(
        stats.contains("a.denoised.exr") && stats.contains("\"denoise\": "),
        "{stats}"
    );
}
