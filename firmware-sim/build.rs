//! Picks the board of a bare-target build and its memory layout: copies `memory/<board>.x` to
//! `OUT_DIR/memory.x` (where the runtime's `link.x` finds it), passes the linker scripts, and
//! sets `cfg(board = "...")`. Sets `cfg(fw_scalar = "f32" | "fix32")`, the firmware's number
//! type (`FirmwareScalar` in src/scalar.rs): `Fix32` on the Cortex-M0 (no FPU), `f32` on the other
//! targets and the host; features `float` and `fixed-point` override it, and with both on
//! `fixed-point` wins (features stay additive: Fix32 runs on every target, FPU or not). Host
//! builds get no board.

use std::{env, fs, path::PathBuf};

fn main() {
    println!("cargo::rustc-check-cfg=cfg(board, values(\"an386\", \"an385\", \"virt\"))");
    println!("cargo::rustc-check-cfg=cfg(fw_scalar, values(\"f32\", \"fix32\"))");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=memory");
    let target = env::var("TARGET").expect("cargo sets TARGET");
    let float = env::var_os("CARGO_FEATURE_FLOAT").is_some();
    let fixed = env::var_os("CARGO_FEATURE_FIXED_POINT").is_some();
    let scalar = match (float, fixed) {
        (_, true) => "fix32",
        (true, false) => "f32",
        // The Cortex-M0 has no FPU: fixed point by default.
        (false, false) if target.starts_with("thumbv6m") => "fix32",
        (false, false) => "f32",
    };
    println!("cargo:rustc-cfg=fw_scalar=\"{scalar}\"");
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let board = if target.starts_with("thumbv7em") {
        "an386"
    } else if target.starts_with("thumbv6m") {
        // An M3 running Cortex-M0 code: a micro:bit (nRF51, 16 KiB of RAM) is too small for
        // the reference solve (M = 1024: about 23 KiB of stack) and the agent loop.
        "an385"
    } else if target.starts_with("riscv32") {
        "virt"
    } else {
        panic!("firmware-sim: no board for target {target}");
    };
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let layout = fs::read(format!("memory/{board}.x")).expect("memory layout of the board");
    fs::write(out.join("memory.x"), layout).expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-cfg=board=\"{board}\"");
    println!("cargo:rustc-env=DSS_BOARD={board}");
    println!("cargo:rustc-env=DSS_TARGET={target}");
    if target.starts_with("riscv32") {
        // riscv-rt's link.x expects the layout (with its REGION_ALIASes) first.
        println!("cargo:rustc-link-arg-bins=-Tmemory.x");
    }
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    if env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        // defmt's string table (its build script puts defmt.x on the link path).
        println!("cargo:rustc-link-arg-bins=-Tdefmt.x");
    }
}
