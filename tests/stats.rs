//! `render --stats FILE.json`: it parses, and its numbers are the summary line's.

use std::process::{Command, Stdio};

fn field(summary: &str, before: &str) -> u64 {
    // "rays: 3600 primary, 9876 bounce, ..." → the number in front of `before`.
    let at = summary
        .find(before)
        .unwrap_or_else(|| panic!("{before:?} not in {summary}"));
    summary[..at]
        .trim_end()
        .rsplit(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn stats_parse_and_match_the_summary_line() {
    let d = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render", "--spp", "3", "--width", "40", "--height", "30", "-o", "a.exr",
        ])
        .args(["--stats", "s.json", "--threads", "2"])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let summary = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{summary}");
    let text = std::fs::read_to_string(d.path().join("s.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["schema"], "pathlight-render-stats");
    assert_eq!(v["version"], 5);
    assert!(v["adaptive"].is_null(), "no adaptive sampling asked");
    assert_eq!(v["scene"]["path"], "bundled");
    assert_eq!(v["scene"]["triangles"], 84 + 1896 + 3674);
    assert_eq!(v["scene"]["lights"], 1);
    assert_eq!(
        (v["scene"]["width"].as_u64(), v["scene"]["height"].as_u64()),
        (Some(40), Some(30))
    );
    assert_eq!(v["settings"]["integrator"], "mis");
    assert_eq!(v["settings"]["error_groups"], "1");
    assert_eq!(v["settings"]["threads"], "2");
    assert_eq!(v["passes"]["rendered"], 3);
    assert_eq!(v["passes"]["total"], 3);
    assert_eq!(v["pass_seconds"].as_array().unwrap().len(), 3);
    for (kind, key) in [
        (" primary", "primary"),
        (" bounce", "bounce"),
        (" shadow", "shadow"),
    ] {
        assert_eq!(
            v["rays"][key].as_u64(),
            Some(field(&summary, kind)),
            "{key}: {summary}"
        );
    }
    assert_eq!(v["rays"]["primary"], 40 * 30 * 3);
    assert_eq!(
        v["dropped_samples"].as_u64(),
        Some(field(&summary, " dropped samples"))
    );
    assert_eq!(v["first_dropped"], serde_json::Value::Null);
    let mrays = v["mrays_per_second"].as_f64().unwrap();
    assert!(
        summary.contains(&format!("{mrays:.2} Mray/s")),
        "{mrays} vs {summary}"
    );
    assert!(v["peak_memory_bytes"].as_u64().unwrap() > 1 << 20);
    // By default one error group: no estimate, and the summary says how to get one.
    assert_eq!(v["error_estimate"], serde_json::Value::Null);
    assert!(
        summary.contains("error not estimated (--error-estimate)")
            && !summary.contains("relative error"),
        "{summary}"
    );
    // With --error-estimate, the estimate as the summary line prints it.
    let out = Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render", "--spp", "3", "--width", "40", "--height", "30", "-o", "e.exr",
        ])
        .args(["--stats", "e.json", "--error-estimate"])
        .current_dir(d.path())
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let summary = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{summary}");
    let text = std::fs::read_to_string(d.path().join("e.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["settings"]["error_groups"], "4");
    let e = &v["error_estimate"];
    let rel = e["relative_standard_error"].as_f64().unwrap();
    assert!(rel > 0.0 && rel < 10.0, "{rel}");
    assert!(
        summary.contains(&format!(
            "relative error {:.3} % ({} pixels)",
            100.0 * rel,
            e["pixels"]
        )),
        "{e} vs {summary}"
    );
    assert!(e["luminance_floor"].as_f64().unwrap() > 0.0);
    assert_eq!(v["outputs"][0], "e.exr");
    // A stats path that cannot be written is refused before rendering.
    let bad = Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render",
            "--spp",
            "1",
            "--stats",
            "no/such/dir/s.json",
            "-o",
            "b.exr",
        ])
        .current_dir(d.path())
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no/such/dir/s.json"));
    assert!(!d.path().join("b.exr").exists());
}

/// Every image records the settings that made it: here the microfacet distribution, in a
/// PNG's text chunks (the film tests cover the EXR and HDR headers).
#[test]
fn images_record_their_settings() {
    let d = tempfile::tempdir().unwrap();
    let ok = Command::new(env!("CARGO_BIN_EXE_pathlight"))
        .args([
            "render", "-q", "--spp", "1", "--width", "8", "--height", "6", "-o", "a.png",
        ])
        .args(["--microfacet", "phong", "--seed", "5"])
        .current_dir(d.path())
        .status()
        .unwrap();
    assert!(ok.success());
    let bytes = std::fs::read(d.path().join("a.png")).unwrap();
    let has = |s: &str| bytes.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(
        has("pathlight:microfacet\0phong"),
        "no microfacet text chunk"
    );
    assert!(has("pathlight:seed\u{0}5"));
    assert!(has("pathlight:integrator\0mis"));
    assert!(
        has("pathlight:error_groups\u{0}1"),
        "no error_groups text chunk"
    );
}
