//! Compiles `crates/fmu` into the drag FMU's binary, `wetclutch_drag.so` in OUT_DIR, which
//! `src/report/fmu.rs` embeds with `include_bytes!`: the service hands out FMUs on a fresh clone
//! with no extra build step (MODEL.md §11).
//!
//! The crate is std only, so one `rustc` call builds it: no nested `cargo` (which would contend
//! for the package-cache and build-directory locks this build holds), no second dependency
//! graph. Always optimised and for x86_64 Linux, the FMU's one platform (`binaries/linux64`),
//! whatever profile builds the service.

use std::env;
use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=crates/fmu/src");
    let out_dir = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let rustc = env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let so = out_dir.join("wetclutch_drag.so");
    let output = Command::new(&rustc)
        .args([
            "--edition=2021",
            "--crate-type=cdylib",
            "--crate-name=wetclutch_drag",
            "--target=x86_64-unknown-linux-gnu",
            "-Copt-level=3",
            "-Ccodegen-units=1",
            "-Cpanic=abort",
            "-Cdebuginfo=0",
            "-Cstrip=symbols",
            "-o",
        ])
        .arg(&so)
        .arg("crates/fmu/src/lib.rs")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {rustc:?} to build the FMU binary: {e}"));
    if !output.status.success() {
        panic!(
            "building the FMU binary (crates/fmu) failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
}
