//! Exports the Embree major version that `embree-sys` was built against
//! (`DEP_EMBREE_MAJOR`, from its `links = "embree"` metadata) as `cfg(embree3)` or
//! `cfg(embree4)`, so the Embree backend can gate the few API differences.

fn main() {
    println!("cargo:rustc-check-cfg=cfg(embree3, embree4)");
    println!("cargo:rerun-if-env-changed=DEP_EMBREE_MAJOR");
    match std::env::var("DEP_EMBREE_MAJOR").as_deref() {
        Ok("3") => println!("cargo:rustc-cfg=embree3"),
        Ok("4") => println!("cargo:rustc-cfg=embree4"),
        other => {
            eprintln!("error: embree-sys reported no usable Embree major version ({other:?})");
            std::process::exit(1);
        }
    }
}
