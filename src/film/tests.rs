use std::path::Path;

use super::*;
use crate::math::Vec3;

/// A small image with a spread of values: dark, mid, bright (> 1) and per-channel variety.
fn test_image(w: usize, h: usize) -> Image {
    Image::from_fn(w, h, |x, row| {
        let t = (x + row * w) as f32 / (w * h) as f32;
        [t * t, 0.5 * t + 0.001, 3.0 * (1.0 - t) + 1e-4]
    })
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read test dir")
        .map(|e| {
            e.expect("dir entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

fn round_trip(name: &str, img: &Image) -> Image {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(name);
    write_image(img, &path).expect("write");
    let back = read_image(&path).expect("read");
    assert_eq!((back.width, back.height), (img.width, img.height));
    back
}

#[test]
fn exr_round_trip_is_exact() {
    let mut img = test_image(13, 7);
    img.data[0] = [-0.25, 1e-7, 12345.5];
    let back = round_trip("a.exr", &img);
    assert_eq!(back, img);
}

#[test]
fn hdr_round_trip_within_rgbe_precision() {
    let img = test_image(17, 9);
    let back = round_trip("a.hdr", &img);
    for (p, q) in img.data.iter().zip(&back.data) {
        // RGBE shares one exponent: each channel has 8 bits relative to the largest channel
        // (step 2^-8 ≈ 0.4% of it; the encoder truncates, so up to 2^-7 ≈ 0.78%, measured 0.72%).
        // Allow 1% of the largest.
        let scale = p.iter().cloned().fold(0.0f32, f32::max);
        for c in 0..3 {
            assert!((p[c] - q[c]).abs() <= 0.01 * scale, "{p:?} vs {q:?}");
        }
    }
}

#[test]
fn png_round_trip_within_one_srgb_step() {
    let img = Image::from_fn(32, 8, |x, row| {
        let t = (x + 32 * row) as f32 / 255.0;
        [t, t * t, 1.0 - t]
    });
    let back = round_trip("a.PNG", &img);
    for (p, q) in img.data.iter().zip(&back.data) {
        for c in 0..3 {
            let step = (linear_to_srgb(p[c].clamp(0.0, 1.0)) - linear_to_srgb(q[c])).abs() * 255.0;
            assert!(step <= 0.5 + 1e-3, "{p:?} vs {q:?}: {step} steps");
        }
    }
    // Out-of-range values are clamped, not wrapped.
    let bright = Image::from_fn(2, 2, |_, _| [4.0, -1.0, 0.5]);
    let back = round_trip("b.png", &bright);
    assert_eq!(back.data[3][0], 1.0);
    assert_eq!(back.data[3][1], 0.0);
}

#[test]
fn srgb_transfer_is_exact_piecewise_curve() {
    // Reference values of the IEC 61966-2-1 curve (a gamma-2.2 curve gives 0.7297 at 0.5).
    assert!((linear_to_srgb(0.5) - 0.735_357).abs() < 1e-5);
    assert!((linear_to_srgb(0.001) - 0.012_92).abs() < 1e-7);
    assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
    for i in 0..=1000 {
        let l = i as f32 / 1000.0;
        assert!((srgb_to_linear(linear_to_srgb(l)) - l).abs() < 1e-5);
    }
}

#[test]
fn top_row_stays_on_top_in_every_format() {
    let red = [1.0, 0.0, 0.0];
    let blue = [0.0, 0.0, 1.0];
    let img = Image::from_fn(4, 3, |_, row| if row == 0 { red } else { blue });
    for name in ["t.exr", "t.hdr", "t.png"] {
        let back = round_trip(name, &img);
        for x in 0..4 {
            assert_eq!(back.get(x, 0), red, "{name}");
            assert_eq!(back.get(x, 2), blue, "{name}");
        }
    }
}

#[test]
fn film_bottom_row_is_last_row_of_file() {
    let (w, h) = (5, 4);
    let mut film = Film::new(w, h);
    let pass: Vec<Vec3> = (0..w * h)
        .map(|i| {
            if i / w == 0 {
                Vec3::new(0.0, 1.0, 0.0)
            } else {
                Vec3::ZERO
            }
        })
        .collect();
    film.add_pass(0, &pass, None);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("film.png");
    write_image(&film.mean(), &path).expect("write");
    let back = read_image(&path).expect("read");
    for x in 0..w {
        assert_eq!(back.get(x, h - 1), [0.0, 1.0, 0.0]);
        assert_eq!(back.get(x, 0), [0.0, 0.0, 0.0]);
    }
}

#[test]
fn write_leaves_no_temp_files_and_replaces_target() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("out.exr");
    write_image(&test_image(3, 3), &path).expect("first write");
    let second = test_image(6, 2);
    write_image(&second, &path).expect("overwrite");
    assert_eq!(files_in(dir.path()), vec!["out.exr".to_string()]);
    assert_eq!(read_image(&path).expect("read"), second);
    assert_eq!(check_output_path(&path).expect("check"), Format::Exr);
    assert_eq!(files_in(dir.path()), vec!["out.exr".to_string()]);
}

#[test]
fn missing_directory_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("nope").join("out.png");
    let err = write_image(&test_image(2, 2), &path).expect_err("must fail");
    assert!(matches!(err, FilmError::MissingDirectory { .. }), "{err}");
    assert!(err.to_string().contains("out.png"), "{err}");
    assert!(check_output_path(&path).is_err());
    assert!(!path.exists());
    assert!(files_in(dir.path()).is_empty());
    // A directory is not an image file name.
    let sub = dir.path().join("d.exr");
    std::fs::create_dir(&sub).expect("mkdir");
    let err = check_output_path(&sub).expect_err("directory");
    assert!(matches!(err, FilmError::IsDirectory { .. }), "{err}");
    assert!(write_image(&test_image(2, 2), &sub).is_err());
}

#[test]
fn unknown_extension_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["out.jpg", "out", "out.exr.bak"] {
        let path = dir.path().join(name);
        let err = check_output_path(&path).expect_err("must fail");
        assert!(matches!(err, FilmError::UnknownFormat { .. }));
        assert!(
            err.to_string().contains(name) && err.to_string().contains(".exr"),
            "{err}"
        );
        assert!(write_image(&test_image(2, 2), &path).is_err());
        assert!(read_image(&path).is_err());
    }
    assert!(files_in(dir.path()).is_empty());
    assert_eq!(
        Format::from_path(Path::new("X.Hdr")).expect("hdr"),
        Format::Hdr
    );
}

#[test]
fn unreadable_files_name_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["bad.exr", "bad.png", "bad.hdr"] {
        let path = dir.path().join(name);
        std::fs::write(&path, b"not an image").expect("write junk");
        let err = read_image(&path).expect_err("junk must not decode");
        assert!(err.to_string().contains(name), "{err}");
        let missing = dir.path().join(format!("missing-{name}"));
        assert!(read_image(&missing).is_err());
    }
}

#[test]
fn invalid_images_are_rejected_before_writing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let empty = Image::new(0, 4);
    let mut short = Image::new(3, 3);
    short.data.pop();
    for img in [empty, short] {
        let err = write_image(&img, &dir.path().join("x.png")).expect_err("invalid");
        assert!(matches!(err, FilmError::InvalidImage { .. }), "{err}");
    }
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn diff_of_identical_images_is_zero() {
    let img = test_image(8, 8);
    let d = diff(&img, &img).expect("same size");
    assert_eq!(d.rmse, 0.0);
    assert_eq!(d.max_abs, 0.0);
    assert_eq!(d.differing_pixels, 0);
    assert_eq!(d.rel_mean_diff, [0.0; 3]);
    assert_eq!(d.mean_a, d.mean_b);
    assert_eq!(rmse(&img, &img), 0.0);
}

#[test]
fn diff_of_known_images() {
    // A: four pixels of 1.0; B: same, but one pixel has red = 3.0 and one has blue = 1.0005.
    let a = Image::from_fn(2, 2, |_, _| [1.0, 1.0, 1.0]);
    let mut b = a.clone();
    b.data[1][0] = 3.0;
    b.data[2][2] = 1.0005;
    let d = diff(&a, &b).expect("same size");
    assert_eq!(d.mean_a, [1.0, 1.0, 1.0]);
    assert!((d.mean_b[0] - 1.5).abs() < 1e-12);
    assert!((d.rel_mean_diff[0] - 0.5 / 1.5).abs() < 1e-12);
    assert_eq!(d.rel_mean_diff[1], 0.0);
    // RMSE over 12 channel values: sqrt((2² + 0.0005²) / 12).
    let expected = ((4.0 + 0.0005f64.powi(2)) / 12.0).sqrt();
    assert!((d.rmse - expected).abs() < 1e-7, "{}", d.rmse);
    assert!((rmse(&a, &b) - expected).abs() < 1e-7);
    assert_eq!(d.max_abs, 2.0);
    // The 0.0005 difference is below the default threshold.
    assert_eq!(d.differing_pixels, 1);
    assert_eq!(
        diff_with_threshold(&a, &b, 1e-4)
            .expect("ok")
            .differing_pixels,
        2
    );
    let table = d.to_string();
    assert!(
        table.contains("RMSE") && table.contains("differing pixels  1"),
        "{table}"
    );

    let other = Image::new(2, 3);
    assert!(matches!(
        diff(&a, &other),
        Err(FilmError::SizeMismatch { .. })
    ));
}

#[test]
fn block_means_tile_the_image() {
    // 10 x 9 image, value = column index; 8 x 8 blocks: 2 x 2 of them, edge blocks partial.
    let img = Image::from_fn(10, 9, |x, row| [x as f32, row as f32, 1.0]);
    let m = block_means(&img, 8);
    assert_eq!(m.len(), 4);
    assert_eq!(m[0], [3.5, 3.5, 1.0]); // columns 0..8, rows 0..8
    assert_eq!(m[1], [8.5, 3.5, 1.0]); // columns 8..10
    assert_eq!(m[2], [3.5, 8.0, 1.0]); // row 8 only
    assert_eq!(m[3], [8.5, 8.0, 1.0]);
}

/// The renamed file gets the permissions an ordinary new file would (umask applied), not the
/// owner-only mode of a default temporary file.
#[cfg(unix)]
#[test]
fn written_file_has_ordinary_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = dir.path().join("plain.txt");
    std::fs::File::create(&plain).expect("create");
    let path = dir.path().join("out.hdr");
    write_image(&test_image(2, 2), &path).expect("write");
    let mode = |p: &Path| std::fs::metadata(p).expect("metadata").permissions().mode() & 0o777;
    assert_eq!(mode(&path), mode(&plain));
}

/// The same image gives the same EXR bytes every time (the encoder's blocks are written
/// in a fixed order), so merged and one-process renders can be compared as files.
#[test]
fn exr_bytes_are_deterministic() {
    let dir = tempfile::tempdir().expect("tempdir");
    let img = test_image(300, 200); // 5 × 4 tiles of 64 × 64
    let bytes: Vec<Vec<u8>> = (0..6)
        .map(|i| {
            let p = dir.path().join(format!("{i}.exr"));
            write_image(&img, &p).expect("write");
            std::fs::read(&p).expect("read")
        })
        .collect();
    assert!(bytes.iter().all(|b| *b == bytes[0]));
}

/// Metadata lands in each format's own place and the pixels still read back.
#[test]
fn metadata_is_written_in_every_format() {
    let dir = tempfile::tempdir().expect("tempdir");
    let img = test_image(5, 4);
    let meta: std::collections::BTreeMap<String, String> = [
        ("pathlight:microfacet".to_string(), "ggx".to_string()),
        ("pathlight:seed".to_string(), "7".to_string()),
    ]
    .into();
    for ext in ["exr", "png", "hdr"] {
        let p = dir.path().join(format!("m.{ext}"));
        write_image_with(&img, &p, &meta).expect("write");
        let back = read_image(&p).expect("read back");
        assert_eq!((back.width, back.height), (5, 4));
        let found: Vec<(String, String)> = match ext {
            "exr" => {
                let m = exr::meta::MetaData::read_from_file(&p, false).expect("exr header");
                let h = &m.headers[0];
                let text = h
                    .shared_attributes
                    .other
                    .iter()
                    .chain(&h.own_attributes.other)
                    .find_map(|(k, v)| match v {
                        exr::meta::attribute::AttributeValue::Text(t) if k == "pathlight" => {
                            Some(t.to_string())
                        }
                        _ => None,
                    })
                    .unwrap_or_default();
                text.lines()
                    .filter_map(|l| l.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            }
            "png" => {
                let dec = png::Decoder::new(std::io::BufReader::new(
                    std::fs::File::open(&p).expect("open"),
                ));
                let reader = dec.read_info().expect("png info");
                reader
                    .info()
                    .uncompressed_latin1_text
                    .iter()
                    .map(|t| (t.keyword.clone(), t.text.clone()))
                    .collect()
            }
            _ => {
                let bytes = std::fs::read(&p).expect("read");
                let text = String::from_utf8_lossy(&bytes);
                text.lines()
                    .take_while(|l| !l.is_empty())
                    .filter_map(|l| l.strip_prefix("# ")?.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect()
            }
        };
        for (k, v) in &meta {
            assert!(
                found.contains(&(k.clone(), v.clone())),
                "{ext}: {k} missing in {found:?}"
            );
        }
    }
}
