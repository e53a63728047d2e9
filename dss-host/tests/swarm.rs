//! Swarm runs: determinism across thread counts, lossy radio, centralised mode, the CLI.

mod common;

use common::assert_finite;
use dss_host::scenario::{Mode, PerOptimizer, Scenario};
use dss_host::swarm::{run, RunOptions};
use std::process::Command;

fn short_quick(ticks: u32) -> Scenario {
    let mut s = Scenario::quick_default();
    s.ticks = ticks;
    s
}

fn json_without_timing(r: &dss_host::metrics::RunResult) -> String {
    let mut v = serde_json::to_value(r).unwrap();
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("threads");
    serde_json::to_string(&v).unwrap()
}

#[test]
fn same_seed_same_results_with_one_or_two_threads() {
    let mut scn = short_quick(40);
    scn.radio.loss = 0.1;
    scn.radio.reorder = true;
    let opts = |threads| RunOptions {
        mode: Mode::Distributed,
        optimizer: scn.optimizer,
        seed: 3,
        threads,
    };
    let one = run(&scn, &opts(1), &|_, _| {});
    let two = run(&scn, &opts(2), &|_, _| {});
    assert_eq!(json_without_timing(&one), json_without_timing(&two));
    assert_eq!(one.trajectories, two.trajectories);
    let other_seed = run(&scn, &RunOptions { seed: 4, ..opts(2) }, &|_, _| {});
    assert_ne!(one.trajectories, other_seed.trajectories);
}

#[test]
fn twenty_percent_loss_runs_to_the_end_and_reports() {
    let mut scn = short_quick(60);
    scn.radio.loss = 0.2;
    let r = run(
        &scn,
        &RunOptions {
            mode: Mode::Distributed,
            optimizer: scn.optimizer,
            seed: 1,
            threads: 2,
        },
        &|_, _| {},
    );
    assert_eq!(r.trajectories[0].len(), 61);
    assert!(r.radio.lost > 0);
    let rate = r.radio.lost as f64 / (r.radio.lost + r.radio.delivered) as f64;
    assert!((rate - 0.2).abs() < 0.02, "{rate}");
    // Under 20 % loss nobody collides and every agent gets at least 0.5 m closer to its goal
    // in the 1.2 s (straight at the speed bound: 1.8 m).
    assert_eq!((r.inter_agent_collisions, r.obstacle_collisions), (0, 0));
    for (k, a) in scn.agents.iter().enumerate() {
        let start = ((a.start[0] - a.goal[0]).powi(2) + (a.start[1] - a.goal[1]).powi(2)).sqrt();
        let left = r.per_agent[k].final_error;
        assert!(left < start - 0.5, "agent {k}: {start} m -> {left} m");
    }
    assert_finite(&r);
}

#[test]
fn centralized_mode_runs_and_never_uses_the_radio() {
    let mut scn = short_quick(10);
    scn.samples = 64;
    scn.centralized_iterations = PerOptimizer::all(3);
    let r = run(
        &scn,
        &RunOptions {
            mode: Mode::Centralized,
            optimizer: scn.optimizer,
            seed: 1,
            threads: 1,
        },
        &|_, _| {},
    );
    assert_eq!(r.radio.frames_sent, 0);
    assert_eq!(r.mode, "centralized");
    // Every agent moves towards its goal (0.2 s: at least 5 cm of the 0.3 m the speed bound
    // allows), without a collision.
    assert_eq!((r.inter_agent_collisions, r.obstacle_collisions), (0, 0));
    for (k, a) in scn.agents.iter().enumerate() {
        let start = ((a.start[0] - a.goal[0]).powi(2) + (a.start[1] - a.goal[1]).powi(2)).sqrt();
        let left = r.per_agent[k].final_error;
        assert!(left < start - 0.05, "agent {k}: {start} m -> {left} m");
    }
}

#[test]
fn bad_scenario_files_give_a_clear_error_and_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("dss-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dss_host::scenario::QUICK_DEFAULT;
    for (name, text, expect) in [
        (
            "unknown-key.toml",
            good.replacen("ticks = ", "tics = ", 1),
            "unknown key",
        ),
        (
            "wrong-type.toml",
            good.replacen("samples = 256", "samples = \"many\"", 1),
            "samples",
        ),
        (
            "negative.toml",
            good.replacen("samples = 256", "samples = -3", 1),
            "samples",
        ),
        ("nan.toml", good.replacen("dt = 0.02", "dt = nan", 1), "dt"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_dss"))
            .arg("run")
            .arg(&path)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name) && err.contains(expect), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}:")) && err.contains(':'),
            "{name}: no line in {err}"
        );
    }
}

#[test]
fn every_shipped_scenario_file_is_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.agents.is_empty());
            n += 1;
        }
    }
    assert!(n >= 7, "{n} scenario files");
}

/// Runs a shipped scenario at its own settings, seed 1, 2 threads.
fn shipped(name: &str) -> dss_host::metrics::RunResult {
    shipped_seed(name, 1)
}

/// Runs a shipped scenario at its own settings with `seed`, 2 threads.
fn shipped_seed(name: &str, seed: u64) -> dss_host::metrics::RunResult {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name);
    let scn = Scenario::load(&path).unwrap();
    run(
        &scn,
        &RunOptions {
            mode: Mode::Distributed,
            optimizer: scn.optimizer,
            seed,
            threads: 2,
        },
        &|_, _| {},
    )
}

#[test]
fn quick_swap_every_agent_arrives_without_collisions() {
    // The default run (the dss method for the unicycle: docs/interaction.md). Paper,
    // distributed Tsallis, unicycle swap: 53.3 % completion; the paper's method on this layout
    // gives 50-100 % by seed (`dss run --paper`), the method 100 % on each of seeds 1-8.
    for seed in 1..=3 {
        let r = shipped_seed("quick-swap-4.toml", seed);
        assert_eq!(
            (r.inter_agent_collisions, r.obstacle_collisions),
            (0, 0),
            "seed {seed}"
        );
        assert_eq!(r.completion_percent, 100.0, "seed {seed}");
    }
}

#[test]
fn quick_dubins_formation_reaches_the_papers_dubins_completion_without_collisions() {
    // Paper, distributed Tsallis, Dubins formation: 100 % completion, 0 collisions.
    let r = shipped("quick-dubins-4.toml");
    assert_eq!((r.inter_agent_collisions, r.obstacle_collisions), (0, 0));
    assert!(r.completion_percent >= 100.0, "{} %", r.completion_percent);
}
