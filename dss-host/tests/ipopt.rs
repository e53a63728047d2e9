//! The IPOPT baseline in the swarm (feature `ipopt`): the centralised mode on the quick swap,
//! and what it refuses.
#![cfg(feature = "ipopt")]

use dss_host::scenario::{Mode, Scenario, Solver};
use dss_host::swarm::{run, runnable, RunOptions};

/// The quick swap of 4 unicycles around a disc, as published, solved by IPOPT.
fn quick_ipopt() -> Scenario {
    let mut s = Scenario::quick_default();
    s.as_published();
    s.solver = Solver::Ipopt;
    s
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
    assert_eq!(r.completion_percent, 100.0, "{:?}", r.per_agent);
    assert_eq!((r.inter_agent_collisions, r.obstacle_collisions), (0, 0));
    assert_eq!(r.optimizer, "ipopt");
    assert!(r.ss.is_none());
    let c = r.ipopt.as_ref().expect("IPOPT counters");
    assert_eq!(c.solves, scn.ticks as u64);
    assert_eq!(
        c.solved + c.time_limit + c.failed.values().sum::<u64>(),
        c.solves
    );
    assert!(c.solved >= c.solves * 9 / 10, "{c:?}");
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["ipopt"]["solves"], scn.ticks as u64);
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
fn the_distributed_mode_and_the_method_keys_are_refused() {
    let scn = quick_ipopt();
    let e = runnable(&scn, Mode::Distributed).unwrap_err();
    assert!(e.contains("centralized mode only"), "{e}");
    let mut method = Scenario::quick_default();
    method.solver = Solver::Ipopt;
    let e = runnable(&method, Mode::Centralized).unwrap_err();
    assert!(e.contains("--paper"), "{e}");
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
