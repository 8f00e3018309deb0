//! Generates the Embree bindings with bindgen from the installed headers.
//!
//! * With `EMBREE_DIR` set, the headers come from `$EMBREE_DIR/include` and the library
//!   from `$EMBREE_DIR/lib`; whichever of `embree4/` or `embree3/` is there is used.
//! * Without it, `embree4/rtcore.h` then `embree3/rtcore.h` are probed in the standard
//!   include paths (`CPATH`, `C_INCLUDE_PATH`, `/usr/local/include`, `/usr/include`).
//!
//! The major version is read from `RTC_VERSION_MAJOR` in `rtcore_config.h`; the matching
//! library (`embree3` / `embree4`) is linked, `cfg(embree3)` / `cfg(embree4)` is set for
//! this crate and `cargo:major=3|4` is exported as links metadata (`DEP_EMBREE_MAJOR`).
//!
//! Some struct fields exist only in some build configurations of Embree
//! (`RTC_MAX_INSTANCE_LEVEL_COUNT > 1`, `RTC_MIN_WIDTH`, `RTC_GEOMETRY_INSTANCE_ARRAY`).
//! Rather than re-evaluating the preprocessor, the generated bindings are inspected and
//! `cfg(rtc_inst_stack_size)`, `cfg(rtc_min_width)`, `cfg(rtc_inst_prim_id)` are set when
//! the corresponding fields are present, so the inline helpers in `lib.rs` mirror the
//! headers exactly.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process;

const INSTALL_HINT: &str = "sudo apt-get install libembree-dev libclang-dev";

/// Where the headers are and which major version they are.
struct Found {
    /// The directory that contains `embree3/` or `embree4/`.
    include: PathBuf,
    major: u32,
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    process::exit(1);
}

fn read_major(config_h: &Path) -> Option<u32> {
    let text = fs::read_to_string(config_h).ok()?;
    text.lines().find_map(|line| {
        let mut words = line.split_whitespace();
        match (words.next(), words.next(), words.next()) {
            (Some("#define"), Some("RTC_VERSION_MAJOR"), Some(v)) => v.parse().ok(),
            _ => None,
        }
    })
}

/// The first of `embree4`, `embree3` found under one of `dirs`.
fn probe(dirs: &[PathBuf]) -> Option<Found> {
    for sub in ["embree4", "embree3"] {
        for dir in dirs {
            let header_dir = dir.join(sub);
            if !header_dir.join("rtcore.h").is_file() {
                continue;
            }
            let config = header_dir.join("rtcore_config.h");
            match read_major(&config) {
                Some(major @ (3 | 4)) => {
                    return Some(Found {
                        include: dir.clone(),
                        major,
                    });
                }
                Some(other) => fail(&format!(
                    "{}: unsupported Embree major version {other} (3 or 4 expected)",
                    config.display()
                )),
                None => fail(&format!(
                    "{}: no RTC_VERSION_MAJOR found; is the Embree installation complete?",
                    config.display()
                )),
            }
        }
    }
    None
}

fn standard_include_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    for var in ["CPATH", "C_INCLUDE_PATH"] {
        if let Some(v) = env::var_os(var) {
            dirs.extend(env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()));
        }
    }
    dirs.push(PathBuf::from("/usr/local/include"));
    dirs.push(PathBuf::from("/usr/include"));
    dirs
}

/// The body of `pub struct NAME { ... }` in the generated bindings, if present.
fn struct_body<'a>(bindings: &'a str, name: &str) -> Option<&'a str> {
    let start = bindings.find(&format!("pub struct {name} {{"))?;
    let rest = &bindings[start..];
    let end = rest.find("\n}")?;
    Some(&rest[..end])
}

fn main() {
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    println!("cargo:rerun-if-env-changed=CPATH");
    println!("cargo:rerun-if-env-changed=C_INCLUDE_PATH");
    println!("cargo:rustc-check-cfg=cfg(embree3, embree4)");
    println!("cargo:rustc-check-cfg=cfg(rtc_inst_stack_size, rtc_min_width, rtc_inst_prim_id)");

    let embree_dir = env::var_os("EMBREE_DIR").map(PathBuf::from);
    let found = match &embree_dir {
        Some(dir) => probe(&[dir.join("include")]).unwrap_or_else(|| {
            fail(&format!(
                "EMBREE_DIR={} has no include/embree4/rtcore.h or include/embree3/rtcore.h",
                dir.display()
            ))
        }),
        None => probe(&standard_include_dirs()).unwrap_or_else(|| {
            fail(&format!(
                "Embree headers not found (embree4/rtcore.h or embree3/rtcore.h). \
                 Install them with `{INSTALL_HINT}`, or set EMBREE_DIR to an Embree \
                 installation (with include/ and lib/)."
            ))
        }),
    };
    let major = found.major;
    let header = found
        .include
        .join(format!("embree{major}"))
        .join("rtcore.h");
    println!("cargo:rerun-if-changed={}", header.display());

    if let Some(dir) = &embree_dir {
        println!(
            "cargo:rustc-link-search=native={}",
            dir.join("lib").display()
        );
    }
    println!("cargo:rustc-link-lib=dylib=embree{major}");
    println!("cargo:rustc-cfg=embree{major}");
    println!("cargo:major={major}");
    println!("cargo:include={}", found.include.display());

    let bindings = bindgen::Builder::default()
        .header(header.to_string_lossy())
        .clang_arg(format!("-I{}", found.include.display()))
        .allowlist_function("rtc.*")
        .allowlist_type("RTC.*")
        .allowlist_var("RTC.*")
        .bitfield_enum("RTC.*Flags")
        .prepend_enum_name(false)
        .derive_default(true)
        .layout_tests(true)
        .generate_comments(true)
        .generate()
        .unwrap_or_else(|e| {
            fail(&format!(
                "bindgen could not parse {}: {e}. libclang is needed: `{INSTALL_HINT}`",
                header.display()
            ))
        })
        .to_string();

    // Configuration-dependent fields of the inline helpers' structs.
    let context = if major == 3 {
        "RTCIntersectContext"
    } else {
        "RTCRayQueryContext"
    };
    let ctx_body = struct_body(&bindings, context).unwrap_or_else(|| {
        fail(&format!(
            "the bindings lack struct {context}; unexpected Embree headers"
        ))
    });
    if ctx_body.contains("pub instStackSize:") {
        println!("cargo:rustc-cfg=rtc_inst_stack_size");
    }
    if ctx_body.contains("pub instPrimID:") {
        println!("cargo:rustc-cfg=rtc_inst_prim_id");
    }
    let width_holder = if major == 3 {
        ctx_body
    } else {
        struct_body(&bindings, "RTCIntersectArguments").unwrap_or("")
    };
    if width_holder.contains("pub minWidthDistanceFactor:") {
        println!("cargo:rustc-cfg=rtc_min_width");
    }

    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_else(|| fail("OUT_DIR is not set")));
    fs::write(out.join("bindings.rs"), bindings)
        .unwrap_or_else(|e| fail(&format!("cannot write the bindings: {e}")));
}
