//! The examples of `dss-core/examples/` run as tests: each one's `run` does its job.

#[path = "../examples/custom_dynamics.rs"]
mod custom_dynamics;
#[path = "../examples/two_agents_admm.rs"]
mod two_agents_admm;

use dss_core::Phase;

#[test]
fn a_custom_double_integrator_gets_around_the_disc_to_its_goal() {
    let o = custom_dynamics::run();
    let arrived = o.arrived_at.expect("it arrives");
    // Coming within 5 cm of a goal 4 m away at up to 2 m/s^2 from rest takes at least 2 s
    // (40 ticks); it arrives within half the run.
    assert!((40..150).contains(&arrived), "arrived at tick {arrived}");
    let end = o.path.last().expect("a path");
    assert!(
        (end[0] - 2.0).hypot(end[1]) < 0.05,
        "it stays: ends at {end:?}"
    );
    assert!(
        o.min_clearance > 0.0,
        "touched the disc: {}",
        o.min_clearance
    );
    // It went around the disc, not through it: some point of the path is beside it.
    assert!(o.path.iter().any(|p| p[0].abs() < 0.1 && p[1].abs() > 0.5));
}

#[test]
fn two_agents_negotiate_a_head_on_swap_over_encoded_frames() {
    let o = two_agents_admm::run();
    eprintln!("{o:?}");
    // Both within the swarm tests' 0.15 m of their goals, never in contact (centres 0.2 m apart
    // at contact), every frame heard.
    assert!(o.final_errors.iter().all(|&e| e < 0.15), "{o:?}");
    assert!(o.min_separation > 0.2, "{o:?}");
    assert_eq!(o.refused, [0, 0]);
    assert!(o.bytes > 0);
    // The tick's exchanges: the states, then per round the copies and the globals, one frame
    // per robot each.
    let phases: Vec<Phase> = o.first_shared_tick.iter().map(|(p, _)| *p).collect();
    assert_eq!(phases.len(), 1 + 2 * 10, "{phases:?}");
    assert_eq!(phases[0], Phase::StateOut);
    assert!(o.first_shared_tick.iter().all(|&(_, frames)| frames == 2));
}
