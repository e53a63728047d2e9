//! The options of the `dss` binary for experiments, run outside the repository on the quick
//! swap cut to a few ticks: `--set` (bad keys and values refused like the file's, exit 2),
//! `--out` checked before the run, `--seeds` (a folder per seed, the printed mean of the
//! per-seed results), `dss bench --threads`, `dss table --format`, the top-level help, and the
//! limits of `--threads` and `faults --ticks`.

mod common;

use common::dss;
use dss_host::scenario::QUICK_DEFAULT;
use serde_json::Value;
use std::path::PathBuf;

fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dss-cli-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The part of an error after the file (and line): "`key`: message".
fn after_file(err: &str) -> &str {
    let at = err
        .find(": `")
        .unwrap_or_else(|| panic!("no key in {err:?}"));
    err[at + 2..].trim_end()
}

#[test]
fn a_bad_set_is_refused_with_the_message_the_file_would_give() {
    let d = dir("set");
    let out = d.join("out");
    for (set, in_file) in [
        ("radio.loss=2", "\n[radio]\nloss = 2\n"),
        ("radio.loss=\"high\"", "\n[radio]\nloss = \"high\"\n"),
        ("radio.los=0.1", "\n[radio]\nlos = 0.1\n"),
        ("samples=0", ""),
    ] {
        let file = d.join("f.toml");
        let src = if in_file.is_empty() {
            QUICK_DEFAULT.replacen("samples = ", "samples = 0 #", 1)
        } else {
            format!("{QUICK_DEFAULT}{in_file}")
        };
        std::fs::write(&file, src).unwrap();
        let by_file = dss(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let by_set = dss(&["run", "--set", set, "--out", out.to_str().unwrap()]);
        assert_eq!(by_file.status.code(), Some(2), "{set}");
        assert_eq!(by_set.status.code(), Some(2), "{set}");
        let (file_err, set_err) = (text(&by_file.stderr), text(&by_set.stderr));
        assert_eq!(after_file(&set_err), after_file(&file_err), "{set}");
        assert!(
            set_err.starts_with(&format!(
                "error: scenarios/quick-swap-4.toml (built in) with {set}"
            )),
            "{set_err}"
        );
        assert!(by_set.stdout.is_empty() && !out.exists(), "{set}: ran");
    }
    let no_value = dss(&["run", "--set", "ticks"]);
    assert_eq!(no_value.status.code(), Some(2));
    assert!(text(&no_value.stderr).contains("expected key=value"));
}

#[test]
fn an_unwritable_out_is_refused_before_the_run() {
    let d = dir("out");
    let file = d.join("a-file");
    std::fs::write(&file, "").unwrap();
    let out = file.join("sub");
    let started = std::time::Instant::now();
    let r = dss(&["run", "--ticks", "200", "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    let err = text(&r.stderr);
    assert!(
        err.starts_with(&format!("error: cannot write to --out {}", out.display())),
        "{err}"
    );
    assert!(r.stdout.is_empty(), "{}", text(&r.stdout));
    assert!(started.elapsed().as_secs_f64() < 5.0, "it ran first");
}

#[test]
fn seeds_run_into_a_folder_each_and_print_the_mean_of_their_results() {
    let d = dir("seeds");
    let r = dss(&[
        "run",
        "--ticks",
        "2",
        "--seeds",
        "4..5",
        "--out",
        d.to_str().unwrap(),
    ]);
    let stdout = text(&r.stdout);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let results: Vec<Value> = [4, 5]
        .iter()
        .map(|k| {
            let path = d.join(format!("seed-{k}")).join("results.json");
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
        })
        .collect();
    assert_eq!(
        (results[0]["seed"].as_u64(), results[1]["seed"].as_u64()),
        (Some(4), Some(5))
    );
    assert_ne!(results[0]["trajectory_cost"], results[1]["trajectory_cost"]);
    assert!(stdout.contains("over 2 seeds (4, 5):"), "{stdout}");
    for (label, key) in [
        ("completion %", "completion_percent"),
        ("inter-agent collisions", "inter_agent_collisions"),
        ("obstacle collisions", "obstacle_collisions"),
    ] {
        let v: Vec<f64> = results.iter().map(|r| r[key].as_f64().unwrap()).collect();
        let mean = (v[0] + v[1]) / 2.0;
        let (min, max) = (v[0].min(v[1]), v[0].max(v[1]));
        let std = (v[0] - v[1]).abs() / 2f64.sqrt();
        let line = format!("  {label} mean {mean:.3} (min {min:.3}, max {max:.3}, std {std:.3})");
        assert!(stdout.lines().any(|l| l == line), "{line:?} in {stdout}");
    }
}

#[test]
fn bench_times_each_thread_count() {
    let r = dss(&["bench", "--agents", "2", "--ticks", "1", "--threads", "1,2"]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let stdout = text(&r.stdout);
    let rows: Vec<&str> = stdout.lines().filter(|l| l.starts_with("| 2 |")).collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    assert!(rows[0].starts_with("| 2 | 1 |") && rows[1].starts_with("| 2 | 2 |"));
    assert!(stdout.contains("speed-up vs 1 thread(s)"), "{stdout}");
}

#[test]
fn table_writes_its_summary_as_json_and_markdown() {
    let d = dir("table");
    let file = d.join("quick-2.toml");
    std::fs::write(&file, QUICK_DEFAULT.replacen("ticks = 300", "ticks = 2", 1)).unwrap();
    let out = d.join("t");
    let common = [
        "table",
        file.to_str().unwrap(),
        "--optimizers",
        "tsallis",
        "--modes",
        "distributed",
        "--seeds",
        "1",
        "--presets",
        "paper",
        "--out",
        out.to_str().unwrap(),
        "--format",
    ];
    let r = dss(&[&common[..], &["json"]].concat());
    assert!(r.status.success(), "{}", text(&r.stderr));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let runs = summary.as_array().unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["task"], "quick-swap-4");
    assert_eq!(runs[0]["ticks"], 2);
    assert!(runs[0]["completion_percent"].is_number());
    assert!(out.join("summary.csv").exists());
    // The run's JSON is kept: markdown from the same runs.
    let r = dss(&[&common[..], &["md"]].concat());
    assert!(text(&r.stdout).contains("kept"), "{}", text(&r.stdout));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 3, "{md}");
    assert!(lines[0].starts_with("| task | preset | mode |"));
    assert!(lines[2].starts_with("| quick-swap-4 | paper | distributed | tsallis | 1 |"));
}

#[test]
fn the_help_has_one_line_per_subcommand_and_the_exit_codes() {
    let r = dss(&["--help"]);
    assert!(r.status.success());
    let help = text(&r.stdout);
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect();
    for sub in ["run", "faults", "table", "bench", "firmware", "single"] {
        let line = commands
            .iter()
            .find(|l| l.trim_start().starts_with(&format!("{sub} ")))
            .unwrap_or_else(|| panic!("{sub} in {help}"));
        assert!(line.len() <= 100, "{line}");
    }
    assert!(help.contains("Exit codes: 0 success; 1 "), "{help}");
    assert!(help.contains("2 bad input"), "{help}");
}

#[test]
fn implausible_thread_counts_and_an_empty_fault_campaign_are_refused() {
    // `--threads 5000` ran for minutes and `faults --ticks 0` passed with nothing checked.
    let d = dir("limits");
    let out = d.join("out");
    let out = out.to_str().unwrap();
    for args in [
        &["run", "--threads", "5000", "--out", out][..],
        &["run", "--threads", "0", "--out", out],
        &["faults", "--threads", "5000"],
        &["bench", "--threads", "1,5000"],
        &["faults", "--ticks", "0"],
    ] {
        let o = dss(args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--threads") || err.contains("--ticks"),
            "{err}"
        );
    }
    assert!(!d.join("out").exists(), "nothing ran");
}

#[test]
fn the_demonstration_key_is_warned_about() {
    let d = dir("demo-key");
    let out = d.join("out").to_string_lossy().into_owned();
    let demo = dss(&["run", "--auth", "--ticks", "1", "--out", &out]);
    assert_eq!(demo.status.code(), Some(0), "{}", text(&demo.stderr));
    assert!(
        text(&demo.stderr).contains("public demonstration key"),
        "{}",
        text(&demo.stderr)
    );
    let key = format!("radio.key={}", "0f".repeat(32));
    let own = dss(&[
        "run", "--auth", "--set", &key, "--ticks", "1", "--out", &out,
    ]);
    assert_eq!(own.status.code(), Some(0), "{}", text(&own.stderr));
    assert!(
        !text(&own.stderr).contains("demonstration"),
        "{}",
        text(&own.stderr)
    );
}
