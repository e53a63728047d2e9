//! The run's pictures: the trajectory picture and the summary figure are written, decoded and
//! non-trivial (size, colours, every agent's colour drawn, the text in the embedded font), and
//! the series they are drawn from hold what the run did.

use dss_host::metrics::RunResult;
use dss_host::plot::palette;
use dss_host::scenario::{Fault, FaultKind, Mode, Scenario};
use dss_host::swarm::{run, run_with_plans, RunOptions};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// The quick swap cut to `ticks`.
fn quick(ticks: u32) -> Scenario {
    let mut s = Scenario::quick_default();
    s.ticks = ticks;
    s
}

fn options(scn: &Scenario, mode: Mode) -> RunOptions {
    RunOptions {
        mode,
        optimizer: scn.optimizer,
        seed: 1,
        threads: 2,
    }
}

fn out_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dss-pictures-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A decoded PNG: width, height and RGB pixels.
fn decode(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).expect("the PNG was written"));
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a PNG frame");
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    let pixels = buf[..info.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, pixels)
}

/// Checks one picture's PNG and SVG: its size, at least `colours` distinct colours, at least
/// `inked` of its pixels not white; returns the pixels and the SVG text.
fn check_picture(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    colours: usize,
    inked: f64,
) -> (Vec<[u8; 3]>, String) {
    let (w, h, pixels) = decode(&dir.join(format!("{name}.png")));
    assert_eq!((w, h), size, "{name}.png");
    let distinct: HashSet<[u8; 3]> = pixels.iter().copied().collect();
    assert!(
        distinct.len() >= colours,
        "{name}.png: {} colours",
        distinct.len()
    );
    let ink = pixels.iter().filter(|p| **p != [255; 3]).count() as f64 / pixels.len() as f64;
    assert!(ink >= inked, "{name}.png: {:.1} % inked", 100.0 * ink);
    let svg =
        std::fs::read_to_string(dir.join(format!("{name}.svg"))).expect("the SVG was written");
    assert!(svg.starts_with("<svg"), "{name}.svg");
    (pixels, svg)
}

fn write(result: &RunResult, scn: &Scenario, dir: &Path) {
    result.write(scn, dir).expect("the outputs are written");
}

#[test]
fn the_trajectory_picture_and_the_summary_show_the_run() {
    let mut scn = quick(150);
    scn.faults.push(Fault {
        agent: 3,
        kind: FaultKind::Crash,
        tick: 60,
        down_ticks: 0,
    });
    let r = run_with_plans(
        &scn,
        &options(&scn, Mode::Distributed),
        &[0, 50],
        &|_, _| {},
    );
    let dir = out_dir("distributed");
    write(&r, &scn, &dir);
    let (pixels, svg) = check_picture(&dir, "trajectories", (1090, 900), 200, 0.03);
    // Every agent's path is drawn in its own colour.
    for i in 0..scn.agents.len() {
        let c = palette::agent(i);
        let n = pixels.iter().filter(|p| **p == [c.0, c.1, c.2]).count();
        assert!(n > 100, "agent {i}: {n} pixels of its colour");
    }
    // The title line and the axes are text in the SVG.
    assert!(svg.contains("quick-swap-4"), "title in the SVG");
    assert!(
        svg.contains("x (m)") && svg.contains("y (m)"),
        "axis names in the SVG"
    );
    assert!(svg.contains("crash"), "the fault named in the SVG");
    assert!(svg.contains("plan at tick"), "the plans in the legend");
    let (_, svg) = check_picture(&dir, "summary", (1350, 820), 50, 0.03);
    for caption in [
        "closest approach",
        "completion",
        "cost per tick",
        "ADMM residuals",
        "compute time",
    ] {
        assert!(svg.contains(caption), "summary panel {caption}");
    }
    // The crashed agent misses its goal: the picture says so by its hollow square, the result
    // by its outcome.
    assert!(!r.per_agent[3].arrived);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_series_hold_the_run_over_time() {
    let scn = quick(60);
    let o = options(&scn, Mode::Distributed);
    let plain = run(&scn, &o, &|_, _| {});
    let planned = run_with_plans(&scn, &o, &[0, 30, 1000], &|_, _| {});
    // Recording plans leaves the run as it was.
    assert_eq!(plain.trajectories, planned.trajectories);
    assert!(plain.series.plans.is_empty());
    let s = &planned.series;
    let ticks = scn.ticks as usize;
    for len in [
        s.min_distance_m.len(),
        s.within_goal.len(),
        s.stage_cost.len(),
        s.tick_wall_s.len(),
    ] {
        assert_eq!(len, ticks);
    }
    let contact = 2.0 * scn.agent_radius;
    assert_eq!(planned.inter_agent_collisions, 0);
    assert!(
        s.min_distance_m.iter().all(|&d| d > contact),
        "no contact, no distance under {contact}"
    );
    assert!(s.stage_cost.iter().all(|c| c.is_finite() && *c > 0.0));
    // Per tick, one residual per ADMM round; the agents disagree a little at every round; the
    // first round has no round before it (no dual residual), the later ones do.
    let rounds = scn.admm_rounds.get(scn.optimizer);
    assert_eq!(s.residuals.len(), ticks);
    for tick in &s.residuals {
        assert_eq!(tick.len(), rounds);
        assert_eq!(tick[0].dual_states_sq, 0.0);
        assert!(tick.iter().all(|r| r.primal_states_sq > 0.0));
    }
    assert!(s
        .residuals
        .iter()
        .any(|t| t[1..].iter().any(|r| r.dual_states_sq > 0.0)));
    assert_eq!(s.mean_residuals().len(), rounds);
    // Plans at the ticks asked for that the run has: from the agent's position then, one point
    // per planning step of the horizon.
    assert_eq!(
        s.plans.iter().map(|p| p.tick).collect::<Vec<_>>(),
        vec![0, 30]
    );
    for plan in &s.plans {
        for (a, path) in plan.paths.iter().enumerate() {
            assert_eq!(path.len(), scn.horizon + 1);
            assert_eq!(path[0], planned.trajectories[a][plan.tick as usize]);
        }
    }
}

#[test]
fn a_centralized_run_draws_its_pictures_without_admm() {
    let scn = quick(40);
    let r = run(&scn, &options(&scn, Mode::Centralized), &|_, _| {});
    assert!(r.series.residuals.is_empty());
    let dir = out_dir("centralized");
    write(&r, &scn, &dir);
    check_picture(&dir, "trajectories", (1090, 900), 100, 0.03);
    let (_, svg) = check_picture(&dir, "summary", (1350, 820), 50, 0.03);
    assert!(svg.contains("no ADMM rounds"));
    let _ = std::fs::remove_dir_all(&dir);
}
