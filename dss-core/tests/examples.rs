//! The examples of `dss-core/examples/` run as tests: each one's `run` does its job.

#[path = "../examples/custom_dynamics.rs"]
mod custom_dynamics;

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
