//! State files: what a damaged, truncated or foreign file gets.

use super::*;
use crate::film::{DroppedAt, StateReader};
use crate::math::Vec3;

fn written(dir: &Path) -> (PathBuf, Film) {
    let mut film = Film::new(4, 3);
    for p in 0..3 {
        let mut s = vec![Vec3::new(0.25, 0.5 * p as f32, 2.0); 12];
        s[5] = Vec3::splat(f32::NAN);
        film.add_pass(p, &s, None);
    }
    let path = dir.join("a.plstate");
    write_state(&film, &test_header(4, 3, 8), &path).expect("write");
    (path, film)
}

fn err_of(path: &Path) -> String {
    match StateReader::open(path).and_then(StateReader::into_film) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn round_trip_keeps_every_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (path, film) = written(dir.path());
    let r = StateReader::open(&path).unwrap();
    assert_eq!(r.header().passes, vec![[0, 3]]);
    assert_eq!(r.header().dropped_pixels, 1);
    assert_eq!(r.header().first_dropped, Some([0, 5]));
    let back = r.into_film().unwrap();
    assert_eq!(back.sums(), film.sums());
    assert_eq!(back.dropped(), 3);
    assert_eq!(back.mean(), film.mean());
}

#[test]
fn damaged_files_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = written(dir.path());
    let bytes = std::fs::read(&path).unwrap();
    let hlen = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let put = |name: &str, b: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let e = err_of(&put("short", &bytes[..bytes.len() - 1]));
    assert!(e.contains("short") && e.contains("truncated"), "{e}");
    let mut long = bytes.clone();
    long.push(0);
    assert!(err_of(&put("long", &long)).contains("trailing data"));
    // One bit of one pixel sum.
    let mut flipped = bytes.clone();
    flipped[12 + hlen + 70] ^= 1;
    assert!(err_of(&put("data", &flipped)).contains("damaged data: checksum mismatch"));
    // A header that still parses: the seed's digit 0 → 1.
    let text = String::from_utf8(bytes[12..12 + hlen].to_vec()).unwrap();
    let at = 12 + text.find("\"seed\": 0").unwrap() + 8;
    let mut seed = bytes.clone();
    seed[at] = b'1';
    assert!(err_of(&put("seed", &seed)).contains("damaged file: checksum mismatch"));
    let mut magic = bytes.clone();
    magic[0] = b'X';
    assert!(err_of(&put("magic", &magic)).contains("not a pathlight render state"));
    assert!(err_of(&put("empty", b"")).contains("not a pathlight render state"));
    let json = text.replace(
        &format!("\"format_version\": {STATE_FORMAT_VERSION}"),
        "\"format_version\": 99",
    );
    let mut v = bytes[..8].to_vec();
    v.extend((json.len() as u32).to_le_bytes());
    v.extend(json.as_bytes());
    v.extend(&bytes[12 + hlen..]);
    assert!(err_of(&put("version", &v)).contains("version 99"));
    assert!(err_of(dir.path()).contains("not a regular file"));
}

#[test]
fn overlapping_passes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = written(dir.path());
    let mut film = StateReader::open(&path).unwrap().into_film().unwrap();
    let e = StateReader::open(&path)
        .unwrap()
        .add_into(&mut film)
        .unwrap_err();
    assert!(e.to_string().contains("overlap"), "{e}");
    let mut other = Film::new(5, 3);
    let e = StateReader::open(&path)
        .unwrap()
        .add_into(&mut other)
        .unwrap_err();
    assert!(e.to_string().contains("resolution"), "{e}");
}

#[test]
fn sums_beyond_what_the_passes_allow_are_refused() {
    // Checksums are right (write_state computes them), the numbers are not: a sum larger
    // than its passes' terms can reach would overflow the film's sums later.
    let dir = tempfile::tempdir().unwrap();
    let (_, film) = written(dir.path());
    let mut big = film.clone();
    big.pixels[0].groups[1][0] = 1i128 << 125;
    let path = dir.path().join("big.plstate");
    write_state(&big, &test_header(4, 3, 8), &path).unwrap();
    assert!(
        err_of(&path).contains("larger than its passes allow"),
        "{}",
        err_of(&path)
    );
    // A surface sum likewise, and more hits than samples.
    let mut surf = Film::with_surface_layers(4, 3, true);
    surf.passes.insert(0..1).unwrap();
    surf.surface.as_mut().unwrap()[2].hits = 2;
    let path = dir.path().join("hits.plstate");
    write_state(&surf, &test_header(4, 3, 8), &path).unwrap();
    assert!(
        err_of(&path).contains("larger than its samples allow"),
        "{}",
        err_of(&path)
    );
    // More dropped samples in a group than the file's passes in that group.
    let mut drops = film.clone();
    drops.dropped.insert(7, [0, 0, 0, 1]);
    let path = dir.path().join("drops.plstate");
    write_state(&drops, &test_header(4, 3, 8), &path).unwrap();
    assert!(
        err_of(&path).contains("more dropped samples than passes"),
        "{}",
        err_of(&path)
    );
    // A first dropped sample outside the image.
    let mut first = film.clone();
    first.first_dropped = Some(DroppedAt {
        pass: 1,
        pixel: 1_000_000,
    });
    let path = dir.path().join("first.plstate");
    write_state(&first, &test_header(4, 3, 8), &path).unwrap();
    assert!(
        err_of(&path).contains("first dropped sample"),
        "{}",
        err_of(&path)
    );
}
