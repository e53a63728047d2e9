//! `dss table` end to end on small scenarios: the files it writes, the summary, resuming, the
//! presets, and the per-agent fields of `results.json` (arrival, clearances, collision events,
//! solver counters) against what they must be.

use dss_host::scenario::QUICK_DEFAULT;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const TICKS: u64 = 60;
const ROUNDS: u64 = 3;
const SS_ITERATIONS: u64 = 2;

/// A fresh directory for one test.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dss-table-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The method keys of the quick default (it carries the unicycle's method settings), dropped so
/// that the small scenarios have only the keys a test gives them.
const METHOD_LINES: [&str; 4] = [
    "# The dss method",
    "plan_dt",
    "avoid_globals",
    "escape_contacts",
];

/// The quick default cut down (60 ticks, M = 64, 3 ADMM rounds), without its method keys and
/// renamed `name`, with three agents 0.3-0.4 m from their goals past the disc, and `extra`
/// top-level keys.
fn small_scenario(name: &str, extra: &str) -> String {
    let head: String = QUICK_DEFAULT
        .split("[[agents]]")
        .next()
        .unwrap()
        .lines()
        .filter(|l| !METHOD_LINES.iter().any(|m| l.starts_with(m)))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(!head.contains("plan_dt"));
    let mut s = head
        .replacen(
            "name = \"quick-swap-4\"",
            &format!("name = \"{name}\"\n{extra}"),
            1,
        )
        .replacen("ticks = 300", &format!("ticks = {TICKS}"), 1)
        .replacen("samples = 256", "samples = 64", 1)
        .replacen("admm_rounds = 10", &format!("admm_rounds = {ROUNDS}"), 1);
    for (start, goal) in [
        ("[-0.8, 0.4, 0]", "[-0.4, 0.4, 0]"),
        ("[0.8, 0.4, 3.14159]", "[0.4, 0.4, 3.14159]"),
        ("[-0.8, -0.4, 0]", "[-0.5, -0.4, 0]"),
    ] {
        s += &format!("[[agents]]\nstart = {start}\ngoal = {goal}\n\n");
    }
    s
}

/// `dss table FILES... ARGS --out OUT`, `args` split at white space; returns stdout.
fn table(files: &[&Path], args: &str, out: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_dss"))
        .arg("table")
        .args(files)
        .args(args.split_whitespace())
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The per-agent fields agree with the run's totals and with their definitions.
fn check_run(r: &Value) {
    assert_eq!(r["schema_version"], 3);
    assert_eq!(r["ticks"], TICKS);
    let agents = r["per_agent"].as_array().unwrap();
    let (mut agent_events, mut obstacle_events) = (0, 0);
    for a in agents {
        let arrived = a["arrived"].as_bool().unwrap();
        match a["arrival_tick"].as_u64() {
            Some(t) => assert!(arrived && t <= TICKS, "{a}"),
            None => assert!(!arrived, "{a}"),
        }
        let contacts = a["collisions_with_agents"].as_array().unwrap();
        let hits = a["collisions_with_obstacles"].as_array().unwrap();
        agent_events += contacts.len();
        obstacle_events += hits.len();
        let to_agents = a["min_separation_agents_m"].as_f64().unwrap();
        let to_obstacles = a["min_separation_obstacles_m"].as_f64().unwrap();
        // Clearances are surface to surface: an agent without contact events stays clear.
        assert_eq!(to_agents < 0.0, !contacts.is_empty(), "{a}");
        assert_eq!(to_obstacles < 0.0, !hits.is_empty(), "{a}");
        // Each agent starts 1.6 m or less from another's centre (1.4 m clearance) and 0.544 m
        // from the disc's surface; the least clearance is at most that.
        assert!(to_agents <= 1.4 && to_obstacles < 0.545, "{a}");
        for e in contacts.iter().chain(hits) {
            assert!(e["tick"].as_u64().unwrap() < TICKS, "{e}");
        }
        // Distributed: one local update per ADMM round and tick, SS_ITERATIONS each.
        let ss = &a["ss"];
        assert_eq!(ss["solves"], TICKS * ROUNDS, "{a}");
        assert_eq!(ss["failed_solves"], 0, "{a}");
        assert_eq!(ss["iterations"], TICKS * ROUNDS * SS_ITERATIONS, "{a}");
        assert_eq!(a["dropped_copies"], 0, "{a}");
    }
    assert_eq!(
        agent_events as u64,
        2 * r["inter_agent_collisions"].as_u64().unwrap()
    );
    assert_eq!(
        obstacle_events as u64,
        r["obstacle_collisions"].as_u64().unwrap()
    );
    assert_eq!(
        r["ss"]["solves"].as_u64().unwrap(),
        TICKS * ROUNDS * agents.len() as u64
    );
    let arrived = agents.iter().filter(|a| a["arrived"] == true).count();
    assert!(
        arrived > 0,
        "no agent arrived, the arrival ticks go untested: {r}"
    );
}

#[test]
fn a_table_of_two_seeds_and_two_presets() {
    let d = dir("two-seeds");
    let plain = d.join("plain.toml");
    let method = d.join("method.toml");
    std::fs::write(&plain, small_scenario("plain", "")).unwrap();
    std::fs::write(&method, small_scenario("method", "plan_dt = 0.04")).unwrap();
    let out = d.join("out");
    let args = "--seeds 1 2 --modes distributed --optimizers tsallis";
    let log = table(&[&plain, &method], args, &out);
    // The plain scenario has no method keys: its method runs are its paper runs, not repeated.
    assert_eq!(log.matches("skipped (no method keys").count(), 2, "{log}");
    let mut files = Vec::new();
    for task in ["method", "plain"] {
        for entry in std::fs::read_dir(out.join(task)).unwrap() {
            files.push(format!(
                "{task}/{}",
                entry.unwrap().file_name().to_string_lossy()
            ));
        }
    }
    files.sort();
    assert_eq!(
        files,
        [
            "method/method-distributed-tsallis-seed1.json",
            "method/method-distributed-tsallis-seed2.json",
            "method/paper-distributed-tsallis-seed1.json",
            "method/paper-distributed-tsallis-seed2.json",
            "plain/paper-distributed-tsallis-seed1.json",
            "plain/paper-distributed-tsallis-seed2.json",
        ]
    );
    for f in &files {
        let r = read(&out.join(f));
        check_run(&r);
        let preset = if f.contains("/method-") {
            "method"
        } else {
            "paper"
        };
        let s = &r["settings"];
        assert_eq!(s["preset"], preset, "{f}");
        assert_eq!(s["method_keys"], f.starts_with("method/"), "{f}");
        let plan_dt = if preset == "method" { 0.04 } else { 0.02 };
        assert_eq!(s["plan_dt"], plan_dt, "{f}");
        assert_eq!(s["admm_rounds"], ROUNDS, "{f}");
        assert!(r.get("trajectories").is_none());
    }
    // The two seeds differ.
    let seed = |k: u32| read(&out.join(format!("plain/paper-distributed-tsallis-seed{k}.json")));
    assert_ne!(seed(1)["trajectory_cost"], seed(2)["trajectory_cost"]);

    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(
        &header[..5],
        ["task", "preset", "mode", "optimizer", "seed"]
    );
    assert_eq!(lines.len(), 1 + files.len(), "{csv}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let first: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(
        &first[..5],
        ["method", "method", "distributed", "tsallis", "1"]
    );
    let r = read(&out.join("method/method-distributed-tsallis-seed1.json"));
    let completion: f64 = first[col("completion_percent")].parse().unwrap();
    assert_eq!(completion, r["completion_percent"].as_f64().unwrap());
    assert_eq!(
        first[col("inter_agent_collisions")],
        r["inter_agent_collisions"].to_string()
    );
    assert_eq!(first[col("skipped_iterations")], "0");
    assert_eq!(first[col("dropped_copies")], "0");
    let least = r["per_agent"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["min_separation_agents_m"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    let shown: f64 = first[col("min_separation_agents_m")].parse().unwrap();
    assert_eq!(shown, least);

    // Again: every JSON is kept, nothing runs, the summary is the same.
    let again = table(&[&plain, &method], args, &out);
    assert_eq!(again.matches(": kept ").count(), 6, "{again}");
    assert_eq!(
        std::fs::read_to_string(out.join("summary.csv")).unwrap(),
        csv
    );
}

#[test]
fn forced_runs_repeat_bit_for_bit_on_any_thread_count() {
    let d = dir("force");
    let plain = d.join("plain.toml");
    std::fs::write(&plain, small_scenario("plain", "")).unwrap();
    let out = d.join("out");
    let args = "--seeds 3 --modes distributed --optimizers cem";
    let path = out.join("plain/paper-distributed-cem-seed3.json");
    table(&[&plain], &format!("{args} --threads 2"), &out);
    let mut first = read(&path);
    let log = table(&[&plain], &format!("{args} --threads 1 --force"), &out);
    assert!(!log.contains("kept"), "{log}");
    let mut second = read(&path);
    assert_eq!(second["threads"], 1);
    for r in [&mut first, &mut second] {
        let o = r.as_object_mut().unwrap();
        o.remove("wall_time_s");
        o.remove("threads");
    }
    assert_eq!(first, second);
    check_run(&first);
}
