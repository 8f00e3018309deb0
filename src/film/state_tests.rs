//! State files: what a damaged, truncated or foreign file gets.

use super::*;
use crate::film::{DroppedAt, ErrorGroups, StateReader};
use crate::math::Vec3;

/// A 4×3 film of `groups` with passes 0..3 (pixel 5 NaN), written as `NAME.plstate`.
fn written_in(dir: &Path, groups: ErrorGroups, name: &str) -> (PathBuf, Film) {
    let mut film = Film::with_layout(4, 3, false, groups);
    for p in 0..3 {
        let mut s = vec![Vec3::new(0.25, 0.5 * p as f32, 2.0); 12];
        s[5] = Vec3::splat(f32::NAN);
        film.add_pass(p, &s, None);
    }
    let path = dir.join(format!("{name}.plstate"));
    write_state(&film, &test_header(4, 3, 8), &path).expect("write");
    (path, film)
}

fn written(dir: &Path) -> (PathBuf, Film) {
    written_in(dir, ErrorGroups::One, "a")
}

/// `bytes` of a state with its header JSON changed by `edit` and the whole-file checksum
/// made right again (the data and its checksum are left as they are).
fn with_header(bytes: &[u8], edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let hlen = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let mut v: serde_json::Value = serde_json::from_slice(&bytes[12..12 + hlen]).unwrap();
    edit(&mut v);
    let json = serde_json::to_vec_pretty(&v).unwrap();
    let mut out = bytes[..8].to_vec();
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(&json);
    out.extend(&bytes[12 + hlen..bytes.len() - 32]);
    let trailer = blake3::hash(&out);
    out.extend(trailer.as_bytes());
    out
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
    for groups in ErrorGroups::ALL {
        let (path, film) = written_in(dir.path(), groups, &format!("g{groups}"));
        let r = StateReader::open(&path).unwrap();
        assert_eq!(r.header().format_version, STATE_FORMAT_VERSION);
        assert_eq!(r.header().passes, vec![[0, 3]]);
        assert_eq!(r.header().dropped_pixels, 1);
        assert_eq!(r.header().first_dropped, Some([0, 5]));
        assert_eq!(r.header().error_groups(), Ok(groups));
        assert_eq!(r.error_groups(), groups);
        let back = r.into_film().unwrap();
        assert_eq!(back.error_groups(), groups);
        assert_eq!(back.sums(), film.sums());
        assert_eq!(back.dropped, film.dropped);
        assert_eq!(back.dropped(), 3);
        assert_eq!(back.mean(), film.mean());
        // 48 bytes per pixel and group, one dropped entry of 4 + 4 per group.
        let hlen = u32::from_le_bytes(std::fs::read(&path).unwrap()[8..12].try_into().unwrap());
        let k = groups.count() as u64;
        assert_eq!(
            std::fs::metadata(&path).unwrap().len(),
            12 + u64::from(hlen) + 12 * 48 * k + (4 + 4 * k) + 32,
            "{groups} groups"
        );
    }
}

#[test]
fn a_format_2_state_is_read_as_four_groups() {
    // The layout before the group count was a setting: format 2, no error_groups setting,
    // four groups. It reads as the film it was, and is written back as format 3.
    let dir = tempfile::tempdir().unwrap();
    let (path, film) = written_in(dir.path(), ErrorGroups::Four, "four");
    let old = with_header(&std::fs::read(&path).unwrap(), |v| {
        v["format_version"] = 2.into();
        v["settings"]
            .as_object_mut()
            .unwrap()
            .remove(ERROR_GROUPS_KEY);
    });
    let v2 = dir.path().join("v2.plstate");
    std::fs::write(&v2, &old).unwrap();
    let r = StateReader::open(&v2).unwrap();
    assert_eq!(r.header().format_version, LEGACY_STATE_FORMAT_VERSION);
    assert_eq!(r.header().error_groups(), Ok(ErrorGroups::Four));
    let back = r.into_film().unwrap();
    assert_eq!(back.error_groups(), ErrorGroups::Four);
    assert_eq!(back.sums(), film.sums());
    assert_eq!(back.dropped, film.dropped);
    let again = dir.path().join("again.plstate");
    let header = StateReader::open(&v2).unwrap().header().clone();
    write_state(&back, &header, &again).unwrap();
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&path).unwrap(),
        "format 2 read and written again is the format 3 file"
    );
}

#[test]
fn unknown_or_missing_group_counts_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = written_in(dir.path(), ErrorGroups::Four, "four");
    let bytes = std::fs::read(&path).unwrap();
    let put = |name: &str, b: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    for (name, count, want) in [
        (
            "three.plstate",
            "3",
            "three.plstate: damaged header: error group count '3' is not one pathlight renders (1 or 4)",
        ),
        (
            "zero.plstate",
            "0",
            "error group count '0' is not one pathlight renders",
        ),
        (
            "word.plstate",
            "four",
            "error group count 'four' is not one pathlight renders",
        ),
        // A count that exists but does not fit the data: the size says so.
        ("one.plstate", "1", "one.plstate: "),
    ] {
        let b = with_header(&bytes, |v| v["settings"][ERROR_GROUPS_KEY] = count.into());
        let e = err_of(&put(name, &b));
        assert!(e.contains(want), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let e = err_of(&put(
        "one.plstate",
        &with_header(&bytes, |v| v["settings"][ERROR_GROUPS_KEY] = "1".into()),
    ));
    assert!(e.contains("bytes, but its header describes"), "{e}");
    let none = with_header(&bytes, |v| {
        v["settings"]
            .as_object_mut()
            .unwrap()
            .remove(ERROR_GROUPS_KEY);
    });
    let e = err_of(&put("none.plstate", &none));
    assert!(
        e.contains("none.plstate: damaged header: no error_groups setting"),
        "{e}"
    );
    let v2 = with_header(&bytes, |v| v["format_version"] = 2.into());
    let e = err_of(&put("v2.plstate", &v2));
    assert!(
        e.contains("v2.plstate: damaged header: a format 2 state has no error_groups setting"),
        "{e}"
    );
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
    assert!(
        err_of(&put("version", &v))
            .contains("version 99, but this pathlight reads versions 2 to 4")
    );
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
    for groups in ErrorGroups::ALL {
        let (_, film) = written_in(dir.path(), groups, "f");
        let k = groups.count();
        // Pixel 1's last group: no pass (four groups) or 3 (one); 2^125 is beyond both.
        let mut big = film.clone();
        big.sums[k + k - 1][0] = 1i128 << 125;
        let path = dir.path().join("big.plstate");
        write_state(&big, &test_header(4, 3, 8), &path).unwrap();
        assert!(
            err_of(&path).contains("larger than its passes allow"),
            "{groups} groups: {}",
            err_of(&path)
        );
        // A sum just within its group's passes is taken.
        let mut fine = film.clone();
        fine.sums[k][0] = 1i128 << 95;
        write_state(&fine, &test_header(4, 3, 8), &path).unwrap();
        assert!(
            StateReader::open(&path).unwrap().into_film().is_ok(),
            "{groups} groups"
        );
        // More dropped samples in a group than the file's passes in that group (3 in
        // one group; group 3 of four holds none).
        let mut drops = film.clone();
        drops
            .dropped
            .insert(7, if k == 1 { [4, 0, 0, 0] } else { [0, 0, 0, 1] });
        write_state(&drops, &test_header(4, 3, 8), &path).unwrap();
        assert!(
            err_of(&path).contains("more dropped samples than passes"),
            "{groups} groups: {}",
            err_of(&path)
        );
    }
    let (_, film) = written(dir.path());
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

/// A 4×3 film of four groups, passes 0..16, then pixels 1 and 6 stopped at 16 and pass 16
/// added to the others, written as `NAME.plstate`.
fn written_with_stops(dir: &Path, name: &str) -> (PathBuf, Film) {
    let mut film = Film::with_layout(4, 3, false, ErrorGroups::Four);
    for p in 0..16 {
        film.add_pass(p, &[Vec3::new(0.25, 0.5 * p as f32, 2.0); 12], None);
    }
    assert_eq!(film.stop_pixels(16, [1, 6]), 2);
    let active: Vec<u32> = (0..12).filter(|&i| i != 1 && i != 6).collect();
    film.add_active_pass(16, &active, &[Vec3::splat(9.0); 10], None);
    let path = dir.join(format!("{name}.plstate"));
    write_state(&film, &test_header(4, 3, 32), &path).expect("write");
    (path, film)
}

#[test]
fn stopped_pixels_round_trip_and_format_3_still_loads() {
    let dir = tempfile::tempdir().unwrap();
    let (path, film) = written_with_stops(dir.path(), "stops");
    let r = StateReader::open(&path).unwrap();
    assert_eq!(r.header().stopped_pixels, 2);
    assert_eq!(r.header().format_version, 4);
    let back = r.into_film().unwrap();
    assert_eq!(back.stops, film.stops);
    assert_eq!(back.active_count(), 10);
    assert_eq!(back.mean(), film.mean());
    assert_eq!(back.pixel_passes(1), 16);
    assert_eq!(back.pixel_passes(2), 17);
    // 48 × 4 bytes per pixel and 8 per stopped pixel.
    let hlen = u32::from_le_bytes(std::fs::read(&path).unwrap()[8..12].try_into().unwrap());
    let size = std::fs::metadata(&path).unwrap().len();
    assert_eq!(size, 12 + u64::from(hlen) + 12 * 192 + 2 * 8 + 32);
    // A format 3 file (no stopped_pixels field) reads as a film with no stops.
    let (plain, plain_film) = written_in(dir.path(), ErrorGroups::Four, "plain");
    let v3 = with_header(&std::fs::read(&plain).unwrap(), |v| {
        v["format_version"] = 3.into();
        v.as_object_mut().unwrap().remove("stopped_pixels");
    });
    let p3 = dir.path().join("v3.plstate");
    std::fs::write(&p3, &v3).unwrap();
    let back3 = StateReader::open(&p3).unwrap().into_film().unwrap();
    assert!(!back3.has_stops());
    assert_eq!(back3.sums(), plain_film.sums());
    // A format 3 file that claims stopped pixels is damaged.
    let bad = with_header(&std::fs::read(&path).unwrap(), |v| {
        v["format_version"] = 3.into();
    });
    let pbad = dir.path().join("bad3.plstate");
    std::fs::write(&pbad, &bad).unwrap();
    assert!(err_of(&pbad).contains("a format 3 state has no stopped pixels"));
}

#[test]
fn damaged_or_conflicting_stops_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = written_with_stops(dir.path(), "stops");
    let bytes = std::fs::read(&path).unwrap();
    // The stop entries are the 16 bytes before the trailer; rewrite them and fix the data
    // checksum in the header, so only the entries are wrong.
    let with_entries = |entries: [[u32; 2]; 2]| {
        let mut b = bytes.clone();
        let at = b.len() - 32 - 16;
        for (k, [p, s]) in entries.iter().enumerate() {
            b[at + 8 * k..at + 8 * k + 4].copy_from_slice(&p.to_le_bytes());
            b[at + 8 * k + 4..at + 8 * k + 8].copy_from_slice(&s.to_le_bytes());
        }
        let hlen = u32::from_le_bytes(b[8..12].try_into().unwrap()) as usize;
        let data = blake3::hash(&b[12 + hlen..b.len() - 32])
            .to_hex()
            .to_string();
        with_header(&b, |v| v["data_blake3"] = data.into())
    };
    for (name, entries) in [
        ("order", [[6, 16], [1, 16]]),
        ("pixel", [[1, 16], [12, 16]]),
        ("zero", [[1, 0], [6, 16]]),
    ] {
        let p = dir.path().join(format!("{name}.plstate"));
        std::fs::write(&p, with_entries(entries)).unwrap();
        let e = err_of(&p);
        assert!(
            e.contains("a stopped-pixel entry is out of range or order"),
            "{name}: {e}"
        );
    }
    // More entries than pixels, in the header.
    let many = with_header(&bytes, |v| v["stopped_pixels"] = 13.into());
    let p = dir.path().join("many.plstate");
    std::fs::write(&p, many).unwrap();
    assert!(err_of(&p).contains("more stopped-pixel entries than pixels"));
    // A part that holds pass 17 of pixel 1, which the file stopped at 16: refused.
    let mut other = Film::with_layout(4, 3, false, ErrorGroups::Four);
    other.add_pass(17, &[Vec3::ONE; 12], None);
    let e = StateReader::open(&path)
        .unwrap()
        .add_into(&mut other)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pixel 1 stopped before pass 16 in one part and holds passes after it"),
        "{e}"
    );
    // A part of the same schedule (the stops, pass 17 of the active pixels) merges.
    let mut same = StateReader::open(&path)
        .unwrap()
        .into_film()
        .unwrap()
        .empty_with_stops();
    let active: Vec<u32> = (0..12).filter(|&i| i != 1 && i != 6).collect();
    same.add_active_pass(17, &active, &[Vec3::ONE; 10], None);
    StateReader::open(&path)
        .unwrap()
        .add_into(&mut same)
        .unwrap();
    assert_eq!(same.pixel_passes(1), 16);
    assert_eq!(same.pixel_passes(0), 18);
}
