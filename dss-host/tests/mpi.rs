//! `dss run --mpi` under Open MPI's `mpirun` on 1 to 4 ranks gives the one-process run (issue
//! 19): results.json, the telemetry and the residuals are the same, timing aside. Needs the
//! `mpi` feature and `mpirun` on the PATH (.ci/run installs Debian's Open MPI for it); without
//! the feature, `--mpi` is refused with a clear error.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A quick crossing of 8 unicycles with every radio effect and an attacker, authenticated
/// frames, a reboot and a crash: every path of the exchange the ranks must reproduce.
#[cfg(feature = "mpi")]
const ARGS: &[&str] = &[
    "run",
    "../scenarios/quick-crossing-8.toml",
    "--ticks",
    "30",
    "--threads",
    "1",
    "--auth",
    "--set",
    "radio.loss=0.1",
    "--set",
    "radio.corruption=0.05",
    "--set",
    "radio.duplication=0.1",
    "--set",
    "radio.reorder=true",
    "--set",
    "radio.latency=1",
    "--set",
    "radio.attack={forged=2,replayed=2}",
    "--set",
    "faults=[{agent=5,kind=\"reboot\",tick=4,down_ticks=3},{agent=2,kind=\"crash\",tick=9}]",
];

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// What must not depend on the ranks: results.json without its timing and commit, the
/// telemetry without its per-tick wall time (the last column), and the residuals.
#[cfg(feature = "mpi")]
fn outcome(dir: &Path) -> (serde_json::Value, Vec<String>, String) {
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .unwrap_or_else(|e| panic!("{}/{f}: {e}", dir.display()))
    };
    let mut results: serde_json::Value = serde_json::from_str(&read("results.json")).unwrap();
    let map = results.as_object_mut().unwrap();
    assert!(map.remove("wall_time_s").is_some());
    map.remove("git_commit");
    let series = read("timeseries.csv")
        .lines()
        .map(|l| l.rsplit_once(',').expect("columns").0.to_string())
        .collect();
    (results, series, read("residuals.csv"))
}

#[cfg(feature = "mpi")]
#[test]
fn one_to_four_ranks_give_the_one_process_run() {
    let single = out_dir("mpi-single");
    let status = Command::new(env!("CARGO_BIN_EXE_dss"))
        .args(ARGS)
        .arg("--out")
        .arg(&single)
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    let want = outcome(&single);
    let radio = &want.0["radio"];
    for effect in ["lost", "duplicated", "corrupted", "injected_forged"] {
        assert!(radio[effect].as_u64().unwrap() > 0, "{effect}: {radio}");
    }
    for ranks in [1, 2, 3, 4] {
        let dir = out_dir(&format!("mpi-{ranks}"));
        let out = Command::new("mpirun")
            .args(["--allow-run-as-root", "--oversubscribe", "-np"])
            .arg(ranks.to_string())
            .arg(env!("CARGO_BIN_EXE_dss"))
            .args(ARGS)
            .arg("--mpi")
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("mpirun on the PATH (Debian: openmpi-bin)");
        assert!(out.status.success(), "{ranks} ranks: {out:?}");
        let got = outcome(&dir);
        assert!(got == want, "{ranks} ranks differ from one process");
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("mpi-ranks.json")).unwrap())
                .unwrap();
        let per_rank = report["per_rank"].as_array().unwrap();
        assert_eq!(per_rank.len(), ranks);
        let agents: Vec<u64> = per_rank
            .iter()
            .flat_map(|r| {
                r["agents"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|a| a.as_u64().unwrap())
            })
            .collect();
        assert_eq!(agents.first(), Some(&0));
        assert_eq!(agents.last(), Some(&8));
    }
}

/// `dss run --mpi` with `args`, its outputs in `out`: asserts that it is refused (exit code 2)
/// with an error that contains `reason`.
fn refused(args: &[&str], out: &str, reason: &str) {
    let run = Command::new(env!("CARGO_BIN_EXE_dss"))
        .args(["run", "--mpi"])
        .args(args)
        .arg("--out")
        .arg(out_dir(out))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains(reason));
}

#[test]
fn mpi_needs_the_distributed_mode() {
    refused(
        &["--mode", "centralized", "--ticks", "1"],
        "mpi-centralized",
        "--mode distributed",
    );
}

#[cfg(not(feature = "mpi"))]
#[test]
fn without_the_feature_mpi_is_refused() {
    refused(&["--ticks", "1"], "mpi-refused", "--features mpi");
}
