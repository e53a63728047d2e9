//! Bad scenario files through the `dss run <file>` binary: each kind of mistake exits with code 2
//! and an error `file:line: `key`: reason` that names the file, the line and the key.

use dss_host::scenario::QUICK_DEFAULT;
use std::path::PathBuf;
use std::process::Command;

/// A fresh directory for one test's files.
fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dss-bad-files-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `dss run <path>`: asserts exit code 2 and returns stderr.
fn run(path: &std::path::Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_dss"))
        .arg("run")
        .arg(path)
        .arg("--out")
        .arg(path.with_extension("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
    assert!(
        !path.with_extension("out").exists(),
        "a bad file produced outputs"
    );
    err
}

/// The 1-based line of the first line of `text` that starts with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starts with {prefix:?}"))
        + 1
}

/// The quick default with the first `from` replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    assert!(QUICK_DEFAULT.contains(from), "{from:?}");
    QUICK_DEFAULT.replacen(from, to, 1)
}

/// Writes `text` as `name` in `d` and [`run`]s it; returns the file's path and the error.
fn write_and_run(d: &std::path::Path, name: &str, text: &str) -> (PathBuf, String) {
    let path = d.join(name);
    std::fs::write(&path, text).unwrap();
    let err = run(&path);
    (path, err)
}

/// Writes `text` as `name` in `d`, runs it, and checks that the error names the file, the line
/// of the first line starting with `line_prefix` and the key; returns the error.
fn check(d: &std::path::Path, name: &str, text: &str, line_prefix: &str, key: &str) -> String {
    let (path, err) = write_and_run(d, name, text);
    let line = line_of(text, line_prefix);
    let at = format!("{}:{line}: `{key}`: ", path.display());
    assert!(err.contains(&at), "expected {at:?} in {err:?}");
    assert_eq!(err.lines().count(), 1, "one line: {err:?}");
    err
}

/// Per case `(name, from, to, line_prefix, key, reason)`: [`check`] of the quick default with
/// `from` replaced by `to` ([`edit`]), whose error must also contain `reason`.
fn check_edits(d: &std::path::Path, cases: &[(&str, &str, &str, &str, &str, &str)]) {
    for &(name, from, to, prefix, key, reason) in cases {
        let e = check(d, name, &edit(from, to), prefix, key);
        assert!(e.contains(reason), "{name}: {e}");
    }
}

#[test]
fn a_wrong_type_names_what_was_expected() {
    let d = dir("type");
    let e = check(
        &d,
        "samples-string.toml",
        &edit("samples = 256", "samples = \"many\""),
        "samples = ",
        "samples",
    );
    assert!(e.contains("string") && e.contains("integer"), "{e}");
}

#[test]
fn a_negative_count() {
    let d = dir("negative");
    for (from, to, prefix, key) in [
        ("ticks = 300", "ticks = -300", "ticks = ", "ticks"),
        ("horizon = 30", "horizon = -30", "horizon = ", "horizon"),
        ("samples = 256", "samples = -256", "samples = ", "samples"),
        (
            "max_neighbours = 4",
            "max_neighbours = -1",
            "max_neighbours = ",
            "max_neighbours",
        ),
        (
            "ss_iterations = 2",
            "ss_iterations = -2",
            "ss_iterations = ",
            "search.ss_iterations",
        ),
        (
            "admm_rounds = 10",
            "admm_rounds = -10",
            "admm_rounds = ",
            "search.admm_rounds",
        ),
        (
            "tsallis = 50",
            "tsallis = -50",
            "centralized_iterations = ",
            "search.centralized_iterations.tsallis",
        ),
    ] {
        let name = format!("{}.toml", key.replace('.', "-"));
        let e = check(&d, &name, &edit(from, to), prefix, key);
        assert!(e.contains("is outside"), "{e}");
    }
    // No agents at all.
    let text = QUICK_DEFAULT.split("[[agents]]").next().unwrap();
    let e = write_and_run(&d, "no-agents.toml", text).1;
    assert!(
        e.contains("no-agents.toml") && e.contains("`agents`"),
        "{e}"
    );
}

/// A key left out, a value of the wrong type, not finite, an unknown key, malformed syntax:
/// per case `(name, from, to, line_prefix, key, reason)`, see [`check_edits`].
#[test]
fn an_edited_line_is_named_with_its_key_and_reason() {
    check_edits(
        &dir("edits"),
        &[
            // A required key missing: in a table, at the top level (the error points at the
            // first line of the file), in an array-of-tables entry.
            (
                "no-rho.toml",
                "rho = 0.2\n",
                "",
                "[search]",
                "search.rho",
                "missing",
            ),
            (
                "no-ticks.toml",
                "ticks = 300\n",
                "",
                "# ",
                "ticks",
                "missing",
            ),
            (
                "no-goal.toml",
                "goal = [1.6, 0.6, 0]\n",
                "",
                "[[agents]]",
                "agents[0].goal",
                "missing",
            ),
            // The wrong type.
            (
                "q-number.toml",
                "q = [0.8, 0.8, 0]",
                "q = 0.8",
                "q = ",
                "cost.q",
                "",
            ),
            (
                "optimizer-number.toml",
                "optimizer = \"tsallis\"",
                "optimizer = 3",
                "optimizer = ",
                "search.optimizer",
                "",
            ),
            (
                "ticks-float.toml",
                "ticks = 300",
                "ticks = 300.5",
                "ticks = ",
                "ticks",
                "",
            ),
            // NaN and infinities.
            (
                "dt-nan.toml",
                "dt = 0.02",
                "dt = nan",
                "dt = ",
                "dt",
                "finite",
            ),
            (
                "dt-inf.toml",
                "dt = 0.02",
                "dt = inf",
                "dt = ",
                "dt",
                "finite",
            ),
            (
                "radius-minus-inf.toml",
                "agent_radius = 0.1",
                "agent_radius = -inf",
                "agent_radius = ",
                "agent_radius",
                "finite",
            ),
            (
                "q-nan.toml",
                "q = [0.8, 0.8, 0]",
                "q = [nan, 0.8, 0]",
                "q = ",
                "cost.q",
                "finite",
            ),
            (
                "start-inf.toml",
                "start = [-1.6, 0.6, 0]",
                "start = [inf, 0.6, 0]",
                "start = ",
                "agents[0].start",
                "finite",
            ),
            (
                "rho-nan.toml",
                "rho = 0.2",
                "rho = +nan",
                "rho = ",
                "search.rho",
                "finite",
            ),
            // Unknown keys.
            (
                "top.toml",
                "ticks = 300",
                "tics = 300",
                "tics = ",
                "tics",
                "unknown key",
            ),
            (
                "nested.toml",
                "rho = 0.2",
                "rhoo = 0.2",
                "rhoo = ",
                "search.rhoo",
                "unknown key",
            ),
            (
                "table.toml",
                "[bounds]",
                "[bound]",
                "[bound]",
                "bound",
                "unknown key",
            ),
            (
                "agent.toml",
                "goal = [1.6, 0.6, 0]",
                "goal = [1.6, 0.6, 0]\ngaol = [0, 0, 0]",
                "gaol = ",
                "agents[0].gaol",
                "unknown key",
            ),
            // Malformed TOML.
            (
                "header.toml",
                "[search]",
                "[search",
                "[search",
                "search",
                "",
            ),
            ("number.toml", "dt = 0.02", "dt = 0.02.5", "dt = ", "dt", ""),
            (
                "array.toml",
                "r = [0.1, 0.05]",
                "r = [0.1, 0.05",
                "r = ",
                "cost.r",
                "",
            ),
            (
                "string.toml",
                "system = \"unicycle\"",
                "system = \"unicycle",
                "system = ",
                "system",
                "",
            ),
            (
                "duplicate.toml",
                "dt = 0.02",
                "dt = 0.02\ndt = 0.03",
                "dt = 0.03",
                "dt",
                "",
            ),
        ],
    );
}

#[test]
fn a_value_out_of_range() {
    let d = dir("range");
    let radio = |body: &str| format!("{QUICK_DEFAULT}\n[radio]\n{body}\n");
    for (name, text, prefix, key) in [
        ("loss.toml", radio("loss = 1.5"), "loss = ", "radio.loss"),
        (
            "corruption.toml",
            radio("corruption = -0.1"),
            "corruption = ",
            "radio.corruption",
        ),
        ("mtu.toml", radio("mtu = 8"), "mtu = ", "radio.mtu"),
        (
            "elite.toml",
            edit("elite = 0.1", "elite = 1.5"),
            "elite = ",
            "search.elite",
        ),
        (
            "q.toml",
            edit("tsallis_q = 0.5", "tsallis_q = 1.0"),
            "tsallis_q = ",
            "search.tsallis_q",
        ),
        (
            "horizon.toml",
            edit("horizon = 30", "horizon = 31"),
            "horizon = ",
            "horizon",
        ),
        (
            "samples.toml",
            edit("samples = 256", "samples = 0"),
            "samples = ",
            "samples",
        ),
        (
            "huge.toml",
            edit("start = [-1.6, 0.6, 0]", "start = [-1.6e39, 0.6, 0]"),
            "start = ",
            "agents[0].start",
        ),
        (
            "in-obstacle.toml",
            edit("start = [-1.6, 0.6, 0]", "start = [0.1, 0.0, 0]"),
            "start = ",
            "agents[0].start",
        ),
        (
            "rounds.toml",
            edit("admm_rounds = 10", "admm_rounds = 456"),
            "admm_rounds = ",
            "search.admm_rounds",
        ),
        (
            "same-start.toml",
            edit("start = [1.6, 0.6, 3.1416]", "start = [-1.6, 0.6, 3.1416]"),
            "start = [-1.6, 0.6, 3.1416]",
            "agents[1].start",
        ),
        (
            "far-goal.toml",
            edit("goal = [1.6, 0.6, 0]", "goal = [1e30, 0.6, 0]"),
            "goal = ",
            "agents[0].goal",
        ),
        (
            "weight.toml",
            edit("r = [0.1, 0.05]", "r = [0.1, -0.05]"),
            "r = ",
            "cost.r",
        ),
        (
            "dims.toml",
            edit("sigma = [0.8, 0.8]", "sigma = [0.8, 0.8, 0.8]"),
            "sigma = ",
            "search.sigma",
        ),
        (
            "approach.toml",
            edit("plan_dt = 0.1", "plan_dt = 0.1\napproach_radius = 0"),
            "approach_radius = ",
            "approach_radius",
        ),
        (
            "ess.toml",
            edit("mppi_eta = 2.0", "mppi_eta = 2.0\nmppi_ess = 1.5"),
            "mppi_ess = ",
            "search.mppi_ess",
        ),
    ] {
        check(&d, name, &text, prefix, key);
    }
}

#[test]
fn an_empty_file() {
    let d = dir("empty");
    for (name, text) in [("empty.toml", ""), ("comments.toml", "# nothing here\n\n")] {
        let (path, e) = write_and_run(&d, name, text);
        let at = format!("{}:1: `name`: ", path.display());
        assert!(e.contains(&at) && e.contains("empty"), "{e}");
    }
}

#[test]
fn a_nonexistent_file() {
    let path = dir("nonexistent").join("no-such-file.toml");
    let e = run(&path);
    assert!(
        e.contains(&format!("{}: cannot read", path.display())),
        "{e}"
    );
    assert!(!e.contains("``"), "no empty key: {e}");
}

#[test]
fn a_bad_per_optimizer_setting() {
    let d = dir("per-optimizer");
    // Each `to` replaces the quick default's line of the key it sets.
    for (name, to, key, expect) in [
        (
            "rounds-cem.toml",
            "admm_rounds = { tsallis = 40, cem = -1, mppi = 50 }",
            "search.admm_rounds.cem",
            "is outside",
        ),
        (
            "rho-mppi.toml",
            "rho = { tsallis = 0.85, cem = 1, mppi = nan }",
            "search.rho.mppi",
            "finite",
        ),
        (
            "rho-missing.toml",
            "rho = { tsallis = 0.85, cem = 1 }",
            "search.rho.mppi",
            "missing",
        ),
        (
            "rho-unknown.toml",
            "rho = { tsallis = 0.85, cem = 1, mppi = 1, ppo = 2 }",
            "search.rho.ppo",
            "unknown",
        ),
        (
            "rounds-string.toml",
            "admm_rounds = \"many\"",
            "search.admm_rounds",
            "a number, or a table",
        ),
        (
            "rounds-float.toml",
            "admm_rounds = { tsallis = 40, cem = 40.5, mppi = 50 }",
            "search.admm_rounds.cem",
            "expected an integer",
        ),
    ] {
        let prefix = &to[..to.find("= ").unwrap() + 2];
        let from = if prefix == "rho = " {
            "rho = 0.2"
        } else {
            "admm_rounds = 10"
        };
        let e = check(&d, name, &edit(from, to), prefix, key);
        assert!(e.contains(expect), "{name}: {e}");
    }
}

#[test]
fn an_mtu_too_small_for_the_largest_message() {
    // A quadcopter's global (30 steps of 12 states and 4 controls) needs over 255 fragments of
    // 16 bytes: it was accepted and the globals were silently never sent.
    let d = dir("mtu-fragments");
    let quad = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/quick-crossing-quadcopter-8.toml"),
    )
    .unwrap();
    let text = format!("{quad}\n[radio]\nmtu = 16\n");
    let err = check(&d, "quad-mtu.toml", &text, "mtu = ", "radio.mtu");
    assert!(err.contains("more than 255 fragments"), "{err}");
    // The least MTU it names is enough.
    let least: usize = err
        .rsplit("at least mtu = ")
        .next()
        .and_then(|s| s.trim_end().trim_end_matches(')').parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    runs_one_tick(
        &d,
        "quad-least",
        &format!("{quad}\n[radio]\nmtu = {least}\n"),
    );
    // The unicycle quick default fits 16-byte frames.
    runs_one_tick(
        &d,
        "uni-mtu",
        &format!("{QUICK_DEFAULT}\n[radio]\nmtu = 16\n"),
    );
}

/// Writes `text` as `name.toml` in `d` and asserts that `dss run` accepts it (one tick).
fn runs_one_tick(d: &std::path::Path, name: &str, text: &str) {
    let path = d.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dss"))
        .args(["run", path.to_str().unwrap(), "--ticks", "1", "--out"])
        .arg(d.join(format!("{name}-out")))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{name}: {err}");
}

#[test]
fn too_many_agents() {
    let d = dir("too-many");
    let mut text = QUICK_DEFAULT.to_string();
    for i in 0..10_001 {
        let (x, y) = (10.0 + (i % 100) as f64, 10.0 + (i / 100) as f64);
        text.push_str(&format!(
            "\n[[agents]]\nstart = [{x}, {y}, 0]\ngoal = [{x}, {y}, 0]\n"
        ));
    }
    let err = write_and_run(&d, "many.toml", &text).1;
    assert!(
        err.contains("`agents`: ") && err.contains("at most 10000"),
        "{err}"
    );
}
