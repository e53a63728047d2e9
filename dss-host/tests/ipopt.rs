//! The IPOPT baseline in the swarm (feature `ipopt`): the centralised mode on the quick swap,
//! the distributed mode on two agents of it, and what it refuses.
#![cfg(feature = "ipopt")]

use dss_host::metrics::RunResult;
use dss_host::scenario::{Mode, Scenario, Solver};
use dss_host::swarm::{run, runnable, RunOptions};

/// The quick swap of 4 unicycles around a disc, as published, solved by IPOPT.
fn quick_ipopt() -> Scenario {
    let mut s = Scenario::quick_default();
    s.as_published();
    s.solver = Solver::Ipopt;
    s
}

/// Asserts that `r` is an IPOPT run that completed without a collision, and that of its
/// `solves` solves (all counted by their outcome) at least 90 % converged.
fn assert_solved_mostly(r: &RunResult, solves: u64) {
    assert_eq!(r.completion_percent, 100.0, "{:?}", r.per_agent);
    assert_eq!((r.inter_agent_collisions, r.obstacle_collisions), (0, 0));
    assert_eq!(r.optimizer, "ipopt");
    assert!(r.ss.is_none());
    let c = r.ipopt.as_ref().expect("IPOPT counters");
    assert_eq!(c.solves, solves);
    assert_eq!(
        c.solved + c.time_limit + c.failed.values().sum::<u64>(),
        c.solves
    );
    assert!(c.solved >= c.solves * 9 / 10, "{c:?}");
    let json = serde_json::to_value(r).unwrap();
    assert_eq!(json["ipopt"]["solves"], solves);
}

#[test]
fn centralized_ipopt_swaps_four_agents_around_the_disc() {
    let scn = quick_ipopt();
    runnable(&scn, Mode::Centralized).expect("the quick swap runs centralised");
    let r = run(
        &scn,
        &RunOptions::of(&scn, Mode::Centralized, 1),
        &|_, _| {},
    );
    assert_solved_mostly(&r, scn.ticks as u64);
}

#[test]
fn a_time_limit_too_short_for_any_solve_holds_the_agents_and_is_reported() {
    let mut scn = quick_ipopt();
    scn.ticks = 5;
    scn.ipopt.time_limit = Some(1e-9);
    let r = run(
        &scn,
        &RunOptions::of(&scn, Mode::Centralized, 1),
        &|_, _| {},
    );
    let c = r.ipopt.as_ref().expect("IPOPT counters");
    assert_eq!((c.solves, c.time_limit, c.ticks_not_solved), (5, 5, 5));
    // The plans held are the rest control: nobody moved.
    assert_eq!(r.trajectories.len(), scn.agents.len());
    for traj in &r.trajectories {
        assert_eq!(traj.len(), 6, "the start and 5 ticks");
        assert!(traj.iter().all(|p| p == &traj[0]), "{traj:?}");
    }
}

#[test]
fn the_method_keys_are_refused() {
    let scn = quick_ipopt();
    runnable(&scn, Mode::Distributed).expect("distributed IPOPT runs");
    let mut method = Scenario::quick_default();
    method.solver = Solver::Ipopt;
    for mode in [Mode::Centralized, Mode::Distributed] {
        let e = runnable(&method, mode).unwrap_err();
        assert!(e.contains("--paper"), "{e}");
    }
}

/// The upper lane of the quick swap: two unicycles 3.2 m apart swapping ends head-on, as
/// published (10 ADMM rounds a tick), solved by IPOPT, for 150 ticks (they arrive at tick 120).
/// With 3 rounds a tick the consensus does not reach the copies (each agent plans the other to
/// give way, both dodge to the same side) and they collide.
fn swap_two() -> Scenario {
    let mut s = quick_ipopt();
    s.agents.truncate(2);
    s.ticks = 150;
    s
}

/// results.json without what depends on the clock (the run's and the solves' wall times).
fn json_without_timing(r: &RunResult) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    let clocked = |c: &mut serde_json::Value| {
        let c = c.as_object_mut().expect("IPOPT counters");
        c.remove("max_solve_s");
        c.remove("total_solve_s");
    };
    clocked(&mut v["ipopt"]);
    for a in v["per_agent"].as_array_mut().unwrap() {
        clocked(&mut a["ipopt"]);
    }
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("threads");
    v
}

#[test]
fn distributed_ipopt_swaps_two_agents_head_on() {
    let scn = swap_two();
    let r = run(
        &scn,
        &RunOptions::of(&scn, Mode::Distributed, 1),
        &|_, _| {},
    );
    // One solve per agent, tick and round, counted per agent and for the run.
    assert_solved_mostly(&r, 2 * 10 * scn.ticks as u64);
    for a in &r.per_agent {
        assert!(a.ss.is_none());
        let own = a.ipopt.as_ref().expect("per-agent IPOPT counters");
        assert_eq!(own.solves, 10 * scn.ticks as u64);
    }
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(
        json["per_agent"][1]["ipopt"]["solves"],
        10 * scn.ticks as u64
    );
}

#[test]
fn distributed_ipopt_gives_the_same_results_on_one_or_two_threads() {
    let mut scn = swap_two();
    scn.ticks = 40;
    let threads = |threads| RunOptions {
        threads,
        ..RunOptions::of(&scn, Mode::Distributed, 1)
    };
    let one = run(&scn, &threads(1), &|_, _| {});
    let two = run(&scn, &threads(2), &|_, _| {});
    assert_eq!(one.threads, 1);
    assert_eq!(two.threads, 2);
    assert_eq!(json_without_timing(&one), json_without_timing(&two));
    assert!(one.ipopt.as_ref().unwrap().solves > 0);
}

#[test]
fn the_scenario_keys_are_read_and_checked() {
    let base = dss_host::scenario::QUICK_DEFAULT.replace(
        "optimizer = \"tsallis\"",
        "optimizer = \"tsallis\"\nsolver = \"ipopt\"",
    );
    let s = Scenario::parse(
        "q.toml",
        &format!("{base}\n[ipopt]\ntime_limit = 0.5\nmax_iterations = 50\n"),
    )
    .expect("valid");
    assert_eq!(s.solver, Solver::Ipopt);
    assert_eq!(
        (s.ipopt.time_limit, s.ipopt.max_iterations),
        (Some(0.5), 50)
    );
    let e = Scenario::parse("q.toml", &format!("{base}\n[ipopt]\ntime_limit = 0\n")).unwrap_err();
    assert!(e.to_string().contains("ipopt.time_limit"), "{e}");
}
