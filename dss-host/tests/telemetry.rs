//! The telemetry of `dss run` through the binary on the quick swap cut to a few ticks:
//! `timeseries.csv` (columns, a row per agent and tick, values that agree with
//! `trajectories.csv` and `results.json`), `residuals.csv`, `--jsonl` (the same rows on
//! stdout, the summary on stderr), and the keys and types of `results.json` (schema 3: git
//! commit, resolved scenario, units, per-agent ids), whose resolved scenario runs the same run.

mod common;

use common::dss_ok;
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Ticks of the runs.
const TICKS: usize = 2;
/// Agents of the quick swap.
const AGENTS: usize = 4;

fn out_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dss-telemetry-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `dss run ARGS` from a directory outside the repository; asserts success.
fn dss_run(args: &[&str]) -> Output {
    dss_ok(&[&["run"], args].concat())
}

/// `dss run --ticks TICKS ARGS --out d` on the quick default ([`dss_run`]).
fn run_ticks(d: &Path, args: &[&str]) -> Output {
    let ticks = TICKS.to_string();
    let mut all = vec!["--ticks", &ticks];
    all.extend_from_slice(args);
    all.extend(["--out", d.to_str().unwrap()]);
    dss_run(&all)
}

/// A CSV file: its header and rows of cells.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

/// The rows of a CSV as maps from column to cell.
fn records(path: &Path) -> Vec<HashMap<String, String>> {
    let (header, rows) = csv(path);
    rows.into_iter()
        .map(|r| {
            assert_eq!(r.len(), header.len(), "{r:?}");
            header.iter().cloned().zip(r).collect()
        })
        .collect()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every numeric key of `v` as a dotted path (`[]` for array entries).
fn numeric_paths(v: &Value, path: String, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(path),
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                numeric_paths(x, p, out);
            }
        }
        Value::Array(a) => a
            .iter()
            .for_each(|x| numeric_paths(x, format!("{path}[]"), out)),
        _ => {}
    }
}

const COLUMNS: &str = "agent,tick,up,px_m,py_m,theta_rad,u_v_m_s,u_omega_rad_s,stage_cost,\
goal_distance_m,nearest_m,ss_best_cost,ss_rejected_samples,ss_skipped_iterations,tick_wall_s";

#[test]
fn timeseries_rows_agree_with_the_trajectories_and_results_json() {
    let d = out_dir("timeseries");
    run_ticks(&d, &["--threads", "2"]);
    let (header, _) = csv(&d.join("timeseries.csv"));
    assert_eq!(header.join(","), COLUMNS);
    let rows = records(&d.join("timeseries.csv"));
    assert_eq!(rows.len(), AGENTS * TICKS);
    let r = json(&d.join("results.json"));
    let (_, traj) = csv(&d.join("trajectories.csv"));
    for (k, row) in rows.iter().enumerate() {
        let (t, a) = (k / AGENTS, k % AGENTS);
        assert_eq!(row["agent"], a.to_string());
        assert_eq!(row["tick"], t.to_string());
        assert_eq!(row["up"], "1");
        // The state after the step is the position of trajectories.csv at tick t + 1, both
        // printed as the f32 they are.
        let at = &traj[a * (TICKS + 1) + t + 1];
        for (col, cell) in [("px_m", &at[2]), ("py_m", &at[3])] {
            let f64_cell: f64 = cell.parse().unwrap();
            assert_eq!(row[col].parse::<f32>().unwrap(), f64_cell as f32, "{row:?}");
            // Printed as the f32 it is, not as a long f64 expansion, in both files.
            assert_eq!(row[col], (f64_cell as f32).to_string());
            assert_eq!(*cell, row[col], "{row:?}");
        }
        for col in ["stage_cost", "nearest_m", "ss_best_cost", "tick_wall_s"] {
            let v: f64 = row[col]
                .parse()
                .unwrap_or_else(|_| panic!("{col}: {row:?}"));
            assert!(v.is_finite() && v >= 0.0, "{col}: {row:?}");
        }
        assert!(row["ss_rejected_samples"].parse::<u32>().is_ok());
        assert!(row["ss_skipped_iterations"].parse::<u32>().is_ok());
        if t + 1 == TICKS {
            let outcome = &r["per_agent"][a];
            // serde_json reads decimals to within an ulp.
            let error = outcome["final_error"].as_f64().unwrap();
            let distance: f64 = row["goal_distance_m"].parse().unwrap();
            assert!(
                (distance - error).abs() <= f64::EPSILON * error,
                "{distance} {error}"
            );
        }
    }
    // Every agent of a tick shares the tick's wall time.
    for tick in rows.chunks(AGENTS) {
        assert!(tick
            .iter()
            .all(|r| r["tick_wall_s"] == tick[0]["tick_wall_s"]));
    }
    // The summed stage costs are the trajectory cost less the terminal term (positive).
    let stages: f64 = rows
        .iter()
        .map(|r| r["stage_cost"].parse::<f32>().unwrap() as f64)
        .sum();
    assert!(stages < r["trajectory_cost"].as_f64().unwrap());
    // The ADMM residuals: a row per tick and round, in order.
    let rounds = r["settings"]["admm_rounds"].as_u64().unwrap() as usize;
    let res = records(&d.join("residuals.csv"));
    assert_eq!(res.len(), TICKS * rounds);
    for (k, row) in res.iter().enumerate() {
        assert_eq!(row["tick"], (k / rounds).to_string());
        assert_eq!(row["round"], (k % rounds).to_string());
        let primal: f64 = row["primal_states"].parse().unwrap();
        assert!(primal.is_finite() && primal >= 0.0);
    }
    assert!(res.iter().any(|r| r["dual_states"] != "0"));
}

#[test]
fn results_json_has_the_schema_3_keys_with_units_for_every_number() {
    let d = out_dir("schema");
    run_ticks(&d, &["--set", "radio.loss=0.125"]);
    let r = json(&d.join("results.json"));
    assert_eq!(r["schema_version"], 3);
    assert!(r["program_version"].is_string());
    let commit = r["git_commit"].as_str().unwrap();
    assert!(
        commit == "unknown"
            || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    let version = Command::new(env!("CARGO_BIN_EXE_dss"))
        .arg("--version")
        .output()
        .unwrap();
    let version = String::from_utf8_lossy(&version.stdout);
    assert!(version.contains(&format!("(commit {commit})")), "{version}");
    let scn = &r["resolved_scenario"];
    assert_eq!(scn["ticks"], 2);
    assert_eq!(scn["radio"]["loss"], 0.125);
    assert_eq!(scn["name"], r["scenario"]);
    assert_eq!(r["settings"]["radio"]["loss"], 0.125);
    let agents = r["per_agent"].as_array().unwrap();
    assert_eq!(agents.len(), AGENTS);
    for (i, a) in agents.iter().enumerate() {
        assert_eq!(a["id"], i);
        assert!(a["final_error"].is_f64() && a["arrived"].is_boolean());
        assert!(a["collisions_with_agents"].is_array());
    }
    let units = r["units"].as_object().unwrap();
    let mut paths = Vec::new();
    for (k, v) in r.as_object().unwrap() {
        if k != "resolved_scenario" && k != "units" {
            numeric_paths(v, k.clone(), &mut paths);
        }
    }
    assert!(paths.len() > 60, "{paths:?}");
    for p in &paths {
        assert!(units.contains_key(p), "no unit for {p}");
    }
    assert_eq!(units["per_agent[].final_error"], "m");
    assert_eq!(units["wall_time_s"], "s");
}

#[test]
fn the_resolved_scenario_runs_the_same_run() {
    let d = out_dir("resolved");
    let first = d.join("first");
    let set = [
        "--set",
        "agents.0.goal=[1.0, 0.5, 0.0]",
        "--set",
        "samples=64",
    ];
    let mut args = vec!["--ticks", "2", "--optimizer", "cem", "--loss", "0.1"];
    args.extend(set);
    args.extend(["--out", first.to_str().unwrap()]);
    dss_run(&args);
    let r = json(&first.join("results.json"));
    let doc: toml::Table = serde_json::from_value(r["resolved_scenario"].clone()).unwrap();
    assert_eq!(doc["search"]["optimizer"].as_str(), Some("cem"));
    let file = d.join("resolved.toml");
    std::fs::write(&file, toml::to_string(&doc).unwrap()).unwrap();
    let again = d.join("again");
    dss_run(&[file.to_str().unwrap(), "--out", again.to_str().unwrap()]);
    let s = json(&again.join("results.json"));
    for key in [
        "trajectory_cost",
        "completion_percent",
        "radio",
        "per_agent",
        "settings",
    ] {
        assert_eq!(r[key], s[key], "{key}");
    }
    let read = |dir: &Path| std::fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    assert_eq!(read(&first), read(&again));
}

#[test]
fn jsonl_streams_the_rows_to_stdout_and_the_summary_to_stderr() {
    let d = out_dir("jsonl");
    let out = run_ticks(&d, &["--seed", "3", "--jsonl"]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("completion"), "{stderr}");
    assert!(!stdout.contains("completion"), "{stdout}");
    let rows = records(&d.join("timeseries.csv"));
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), rows.len());
    for (line, row) in lines.iter().zip(&rows) {
        let value: Value = serde_json::from_str(line).unwrap();
        let obj = value.as_object().unwrap();
        assert_eq!(obj.len(), row.len() + 1);
        assert_eq!(obj["seed"], 3);
        assert_eq!(obj["up"], true);
        for (col, cell) in row {
            if col == "up" {
                continue;
            }
            // The same number as the CSV cell, in the same digits.
            assert!(obj[col.as_str()].is_number(), "{col}: {line}");
            assert!(
                line.contains(&format!("\"{col}\":{cell}")),
                "{col}: {cell} in {line}"
            );
        }
    }
}

#[test]
fn the_centralized_mode_has_the_joint_search_per_agent_and_no_residuals() {
    let d = out_dir("centralized");
    run_ticks(&d, &["--mode", "centralized"]);
    let rows = records(&d.join("timeseries.csv"));
    assert_eq!(rows.len(), AGENTS * TICKS);
    for tick in rows.chunks(AGENTS) {
        assert!(tick
            .iter()
            .all(|r| r["ss_best_cost"] == tick[0]["ss_best_cost"]));
        assert!(!tick[0]["ss_best_cost"].is_empty());
    }
    let (header, res) = csv(&d.join("residuals.csv"));
    assert_eq!(
        header.join(","),
        "tick,round,primal_states,primal_controls,dual_states,dual_controls"
    );
    assert!(res.is_empty());
}
