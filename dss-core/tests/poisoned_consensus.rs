//! One bad copy or global must not freeze a neighbourhood (issue 21, item 2): a trajectory heard
//! from another agent is checked against the state it should start from
//! (`AgentConfig::max_deviation`), so a copy with `x0` near 1e20 (finite, so valid on the wire)
//! is refused instead of dragging the global to 5e19, overflowing every sample's consensus term
//! and leaving the plan where it was for every SS iteration.

mod common;

use common::{unicycle_cost, unicycle_ss};
use dss_core::{Agent, AgentConfig, InboxError, SsConfig, TrackingCost, Unicycle};

const H: usize = 8;
type Small = Agent<f32, Unicycle, 3, 2, 0, 4, H, 64>;

const START: [f32; 3] = [0.0, 0.0, 0.0];
const NEIGHBOUR: [f32; 3] = [0.6, 0.0, core::f32::consts::PI];

/// Agent 0 at the origin driving to (1, 0), agent 1 heard 0.6 m ahead, facing it; `edit`
/// changes the configuration. After the call agent 1 is a neighbour and the first local update
/// has run.
fn agent_with_neighbour(edit: impl FnOnce(&mut AgentConfig<f32, 2>)) -> Small {
    let mut cost = unicycle_cost([1.0, 0.0]);
    cost.agent_radius = 0.1;
    let mut config = AgentConfig::new(0, unicycle_ss(64, H, 2), 0.02);
    config.seed = 1;
    edit(&mut config);
    let mut a = Small::new(Unicycle, cost, config).unwrap();
    a.begin_tick(0, &START).unwrap();
    a.hear_state(1, &NEIGHBOUR).unwrap();
    a.select_neighbours();
    assert_eq!(a.neighbours().collect::<Vec<_>>(), [1]);
    a.local_update(0).unwrap();
    a
}

/// The poisoned copy of agent 0 that agent 1 sends: rolled out from a state near 1e20.
fn poison(a: &mut Small) -> Result<(), InboxError> {
    let rest = [[0.0f32; 2]; H];
    a.hear_copy(1, &[1e20, 0.0, 0.0], &rest)
}

/// Runs the rest of round 0 and round 1's local update; returns the skipped iterations of it.
fn next_round_skips(a: &mut Small) -> u32 {
    let _ = a.global_update();
    let _ = a.dual_update();
    a.local_update(1).unwrap().skipped_iterations
}

#[test]
fn without_the_bound_one_copy_freezes_the_plan() {
    // The failure the bound prevents, with the check switched off: the global moves to about
    // 5e19, the consensus term of the own block overflows for every sample, and every SS
    // iteration of the next round is skipped (the plan stays where it was).
    let mut a = agent_with_neighbour(|c| c.max_deviation = f32::MAX);
    poison(&mut a).expect("accepted without the bound");
    let (global, copies) = a.global_update();
    assert_eq!(copies, 1);
    assert!(global.x[0][0] > 1e19, "{}", global.x[0][0]);
    let _ = a.dual_update();
    let status = a.local_update(1).unwrap();
    assert!(status.iterations > 0);
    assert_eq!(
        status.skipped_iterations, status.iterations,
        "every iteration skipped"
    );
}

#[test]
fn a_copy_far_from_the_own_state_is_refused_and_the_search_goes_on() {
    let mut a = agent_with_neighbour(|_| {});
    let plan_before = a.plan().to_vec();
    assert_eq!(poison(&mut a), Err(InboxError::Implausible { sender: 1 }));
    let (global, copies) = a.global_update();
    assert_eq!(copies, 0, "the refused copy is not averaged");
    assert!(global.x.iter().flatten().all(|v| v.abs() < 10.0));
    let _ = a.dual_update();
    let status = a.local_update(1).unwrap();
    assert_eq!(status.skipped_iterations, 0);
    assert_ne!(a.plan(), &plan_before[..], "the plan still moves");
}

#[test]
fn controls_beyond_the_bounds_are_refused() {
    let mut a = agent_with_neighbour(|_| {});
    // 200 m/s for one step: the states stay within 4 m of the start, the control does not.
    let mut u = [[0.0f32; 2]; H];
    u[0][0] = 200.0;
    let at = [0.01, 0.0, 0.0];
    assert_eq!(
        a.hear_copy(1, &at, &u),
        Err(InboxError::Implausible { sender: 1 })
    );
    u[0][0] = 1.5;
    assert_eq!(a.hear_copy(1, &at, &u), Ok(()), "within the bounds");
}

#[test]
fn a_global_far_from_its_senders_state_is_refused() {
    let mut a = agent_with_neighbour(|_| {});
    let mut global = dss_core::Trajectory::<f32, 3, 2, H>::rollout(
        &Unicycle,
        0.02,
        &NEIGHBOUR,
        &[[0.5, 0.0]; H],
    );
    assert_eq!(a.hear_global(1, &global), Ok(()), "an honest global");
    global.x[H - 1][1] = 5e19;
    assert_eq!(
        a.hear_global(1, &global),
        Err(InboxError::Implausible { sender: 1 })
    );
}

#[test]
fn a_bad_copy_within_the_bound_moves_the_global_by_a_bounded_amount() {
    // The worst copy the bound admits: every state max_deviation from the own state.
    let tol = 100.0f32;
    let own = agent_with_neighbour(|_| {}).own_trajectory();
    let mut bad = agent_with_neighbour(|_| {});
    let far = [START[0] + tol - 1.0, START[1], START[2]];
    bad.hear_copy(1, &far, &[[0.0, 0.0]; H]).unwrap();
    let (global, copies) = bad.global_update();
    assert_eq!(copies, 1);
    let n = (copies + 1) as f32;
    for t in 0..H {
        for k in 0..3 {
            let moved = (global.x[t][k] - own.x[t][k]).abs();
            assert!(moved <= 2.0 * tol / n, "x[{t}][{k}] moved {moved}");
        }
    }
    // And the search still runs on it.
    assert_eq!(next_round_skips(&mut bad), 0);
}

#[test]
fn the_bound_must_be_positive() {
    let ss = SsConfig::new(64, H, 2, [0.8, 0.8]);
    let cost = TrackingCost::new([1.0; 3], [1.0; 3], [0.1; 2], [1.0, 0.0, 0.0]);
    for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut config = AgentConfig::new(0, ss, 0.02);
        config.max_deviation = bad;
        assert!(Small::new(Unicycle, cost.clone(), config).is_err(), "{bad}");
    }
}
