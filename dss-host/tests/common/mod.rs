//! Helpers that several integration test binaries share; each binary uses some of them.
#![allow(dead_code)]

use dss_host::metrics::RunResult;
use std::process::{Command, Output};

/// `dss ARGS` from a directory outside the repository.
pub fn dss(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dss"))
        .current_dir(std::env::temp_dir())
        .args(args)
        .output()
        .unwrap()
}

/// [`dss`] that must succeed (its stderr is the failure's message).
pub fn dss_ok(args: &[&str]) -> Output {
    let out = dss(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Every executed position of every agent of `r` is finite.
pub fn assert_finite(r: &RunResult) {
    let finite = r
        .trajectories
        .iter()
        .flatten()
        .flatten()
        .all(|v| v.is_finite());
    assert!(finite, "a non-finite executed position");
}
