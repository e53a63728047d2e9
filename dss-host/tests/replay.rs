//! The replay (`replay.html`) of a `dss run`, opened in a real browser: headless Chromium
//! (Debian's `chromium`, installed by `.ci/run`) loads the file at a tick given in the address,
//! and the test reads back what the page drew (`--dump-dom`: the status the page's script
//! writes after drawing, from the canvas's own pixels) and a `--screenshot` (size, colours).
//!
//! Without a `chromium` binary (or `DSS_CHROMIUM`, a path to one) the test fails, unless
//! `DSS_SKIP_BROWSER=1` says to skip it.

mod common;

use common::dss_ok;
use dss_host::plot::palette;
use dss_host::scenario::QUICK_DEFAULT;
use serde_json::Value;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Ticks of the test run, and the plan ticks it records.
const TICKS: u32 = 40;
const PLAN_TICKS: &str = "0,20";

/// The quick swap cut to [`TICKS`] with 64 samples, plus two agents that start overlapping (an
/// inter-agent collision in the first step) and agent 3 crashing at tick 15.
fn scenario() -> String {
    let mut s = QUICK_DEFAULT
        .replacen("ticks = 300", &format!("ticks = {TICKS}"), 1)
        .replacen("samples = 256", "samples = 64", 1);
    assert!(s.contains(&format!("ticks = {TICKS}")) && s.contains("samples = 64"));
    s += "\n[[agents]]\nstart = [0, 1.5, 0]\ngoal = [0.5, 1.5, 0]\n";
    s += "\n[[agents]]\nstart = [0.15, 1.5, 0]\ngoal = [-0.5, 1.5, 0]\n";
    s += "\n[[faults]]\nagent = 3\nkind = \"crash\"\ntick = 15\n";
    s
}

/// The browser to run: `DSS_CHROMIUM`, else `chromium` on the PATH; `None` when there is none
/// and `DSS_SKIP_BROWSER=1` skips the test. Panics when it is missing and not skipped.
fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("DSS_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let on_path = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("chromium"))
            .find(|p| p.is_file())
    });
    if on_path.is_some() {
        return on_path;
    }
    if std::env::var("DSS_SKIP_BROWSER").is_ok_and(|v| v == "1") {
        eprintln!("replay test SKIPPED: no chromium (DSS_SKIP_BROWSER=1)");
        return None;
    }
    panic!(
        "no `chromium` on the PATH: the replay test needs headless Chromium \
         (`apt-get install chromium`; .ci/run installs it), or DSS_CHROMIUM=/path/to/chromium; \
         DSS_SKIP_BROWSER=1 skips this test"
    );
}

/// Runs headless Chromium on `url` with `args` (in a fresh profile under `dir`), at most two
/// minutes; returns its standard output.
fn browse(browser: &Path, dir: &Path, args: &[&str], url: &str) -> String {
    static RUNS: AtomicUsize = AtomicUsize::new(0);
    let profile = dir.join(format!("profile-{}", RUNS.fetch_add(1, Ordering::Relaxed)));
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(["--hide-scrollbars", "--force-device-scale-factor=1"])
        .args(args)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("starting {}: {e}", browser.display()));
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium took over 2 minutes on {url}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "chromium {args:?} {url}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 from --dump-dom")
}

/// The status the page wrote after drawing, from the DOM Chromium dumped.
fn status(dom: &str) -> Value {
    let start = dom
        .find("id=\"status\"")
        .unwrap_or_else(|| panic!("no status element in the DOM:\n{dom}"));
    let text = &dom[start..];
    let text = &text[text.find('>').unwrap() + 1..text.find("</output>").unwrap()];
    assert!(
        !text.is_empty(),
        "the page wrote no status (did its script run?)"
    );
    serde_json::from_str(text).unwrap_or_else(|e| panic!("status {text}: {e}"))
}

/// `trajectories.csv`: per agent, per tick, x and y.
fn trajectories(dir: &Path) -> Vec<Vec<[f64; 2]>> {
    let csv = std::fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let a = f[0] as usize;
        if out.len() <= a {
            out.resize(a + 1, Vec::new());
        }
        out[a].push([f[2], f[3]]);
    }
    out
}

/// The collision events of `results.json` that began by `tick` (contact in the step from
/// `c.tick` to `c.tick + 1`), each pair once.
fn contacts_by(results: &Value, tick: u64) -> usize {
    let mut n = 0;
    for (a, agent) in results["per_agent"].as_array().unwrap().iter().enumerate() {
        for c in agent["collisions_with_agents"].as_array().unwrap() {
            let pair_once = c["agent"].as_u64().unwrap() as usize > a;
            n += (pair_once && c["tick"].as_u64().unwrap() < tick) as usize;
        }
        for c in agent["collisions_with_obstacles"].as_array().unwrap() {
            n += (c["tick"].as_u64().unwrap() < tick) as usize;
        }
    }
    n
}

/// Checks a status against the run: the tick, every agent drawn where the run has it, in its
/// own colour, the canvas inked, the plan from the plan tick `plan_tick`, the collision rings
/// and fault marks of the events so far.
fn check(s: &Value, tick: u32, plan_tick: u32, dir: &Path, results: &Value) {
    let agents = results["agents"].as_u64().unwrap();
    assert_eq!(s["tick"], tick, "{s}");
    assert_eq!(s["agents"], agents, "{s}");
    assert_eq!(s["agents_drawn"], agents, "{s}");
    assert_eq!(s["plan_tick"], plan_tick, "{s}");
    assert!(s["plan_points"].as_u64().unwrap() >= 2, "{s}");
    assert_eq!(s["obstacles_drawn"], 1, "{s}");
    assert_eq!(s["faults_drawn"], (tick >= 15) as u64, "{s}");
    assert_eq!(
        s["contacts_drawn"].as_u64().unwrap() as usize,
        contacts_by(results, tick as u64),
        "{s}"
    );
    let paths = trajectories(dir);
    for (i, p) in s["positions"].as_array().unwrap().iter().enumerate() {
        let want = paths[i][tick as usize];
        for k in 0..2 {
            let got = p[k].as_f64().unwrap();
            assert!(
                (got - want[k]).abs() <= 0.6e-4,
                "agent {i}: {p} at {want:?}"
            );
        }
    }
    let pixels = s["pixels"].as_u64().unwrap();
    assert_eq!(pixels, 960 * 720, "{s}");
    let inked = s["inked"].as_u64().unwrap();
    assert!(inked * 50 > pixels, "{inked} of {pixels} pixels inked");
    let counts = s["colour_pixels"].as_array().unwrap();
    for i in 0..agents as usize {
        let c = palette::agent(i);
        let hex = format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2);
        let n = counts[i].as_u64().unwrap();
        // A disc of 0.1 m is about 18 pixels across at this scale: hundreds of its pixels.
        assert!(n > 100, "agent {i} ({hex}): {n} pixels of its colour; {s}");
        let seen = s["colours_seen"].as_array().unwrap();
        assert!(seen.iter().any(|v| v == &hex), "{hex} not seen: {s}");
    }
}

/// The distinct colours and the size of a PNG screenshot.
fn screenshot_colours(path: &Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(std::fs::File::open(path).expect("the screenshot"));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let step = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("screenshot in {other:?}"),
    };
    let colours: HashSet<&[u8]> = buf[..info.buffer_size()]
        .chunks_exact(step)
        .map(|p| &p[..3])
        .collect();
    (info.width, info.height, colours.len())
}

#[test]
fn the_replay_renders_the_run_in_headless_chromium() {
    let Some(browser) = chromium() else { return };
    let dir = std::env::temp_dir().join(format!("dss-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scn = dir.join("replay-test.toml");
    std::fs::write(&scn, scenario()).unwrap();
    let out = dir.join("out");
    let run = dss_ok(&[
        "run",
        scn.to_str().unwrap(),
        "--plan-ticks",
        PLAN_TICKS,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&run.stdout).contains("replay.html"));
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["agents"], 6);
    assert!(
        results["inter_agent_collisions"].as_u64().unwrap() >= 1,
        "the overlapping start is a collision"
    );
    let page = out.join("replay.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"));
    let url = format!("file://{}", page.display());

    let started = Instant::now();
    // The page's status after loading it with `query` (`?...` or `#...`).
    let load = |query: &str| {
        status(&browse(
            &browser,
            &dir,
            &["--dump-dom"],
            &format!("{url}{query}"),
        ))
    };
    let late = load("?tick=30");
    check(&late, 30, 20, &out, &results);
    assert_eq!(late["plan_agent"], 0, "agent 0's plan by default");
    // The fragment, every agent's plan, before the second plan tick.
    let early = load("#tick=10&agent=-2");
    check(&early, 10, 0, &out, &results);
    assert_eq!(early["plan_agent"], -2);
    assert!(
        early["plan_points"].as_u64() > late["plan_points"].as_u64(),
        "every agent's plan has more points than one agent's"
    );
    assert_ne!(early["positions"], late["positions"], "the agents moved");

    let shot = dir.join("replay.png");
    let arg = format!("--screenshot={}", shot.display());
    browse(
        &browser,
        &dir,
        &[&arg, "--window-size=1100,1000"],
        &format!("{url}?tick={TICKS}"),
    );
    let (w, h, colours) = screenshot_colours(&shot);
    assert_eq!((w, h), (1100, 1000));
    assert!(colours >= 60, "{colours} colours in the screenshot");
    eprintln!(
        "chromium: three loads in {:.1} s; replay.html {} bytes",
        started.elapsed().as_secs_f64(),
        html.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
