//! A neighbour's state is believed only where the neighbour can have got to since it was last
//! heard: within its model's reach under the control bounds over the ticks elapsed (plus 25 %
//! and 5 cm). A holder of the swarm key who puts a real agent somewhere else is refused
//! (`InboxError::Implausible`, counted by the caller, nothing applied); honest motion is not.

mod common;

use common::{unicycle_cost, unicycle_ss};
use dss_core::{Agent, AgentConfig, Dubins, InboxError, SsConfig, Unicycle};

const H: usize = 10;
const M: usize = 16;
/// Control period in seconds; the unicycle's speed bound is 1.5 m/s, so it moves at most
/// 0.15 m a tick.
const DT: f32 = 0.1;
type Robot = Agent<f32, Unicycle, 3, 2, 0, 5, H, M>;

fn config(ss: SsConfig<f32, 2>) -> AgentConfig<f32, 2> {
    let mut config = AgentConfig::new(0, ss, DT);
    config.rounds = 1;
    config.neighbour_radius = 6.0;
    config
}

fn robot() -> Robot {
    Agent::new(
        Unicycle,
        unicycle_cost([2.0, 1.0]),
        config(unicycle_ss(M, H, 1)),
    )
    .unwrap()
}

fn tick(a: &mut Robot, t: u32, heard: &[(u16, [f32; 3])]) -> Vec<Result<(), InboxError>> {
    a.begin_tick(t, &[0.0; 3]).unwrap();
    let out = heard.iter().map(|(id, x)| a.hear_state(*id, x)).collect();
    a.select_neighbours();
    out
}

#[test]
fn a_state_farther_than_the_sender_can_move_is_refused() {
    let mut a = robot();
    assert_eq!(tick(&mut a, 0, &[(1, [1.0, 0.0, 0.0])]), [Ok(())]);
    // At full speed for one tick (0.15 m): believed. Then, in the same tick, the same sender
    // said to be 1 m away from there (an impersonation): refused, the first state kept.
    let moved = [1.15, 0.0, 0.0];
    let elsewhere = [1.15, 1.0, 0.0];
    assert_eq!(
        tick(&mut a, 1, &[(1, moved), (1, elsewhere)]),
        [Ok(()), Err(InboxError::Implausible { sender: 1 })]
    );
    // 1.85 m in one tick: refused; a sender never heard before is believed anywhere.
    assert_eq!(
        tick(&mut a, 2, &[(1, [3.0, 0.0, 0.0]), (2, [-4.0, 3.0, 0.0])]),
        [Err(InboxError::Implausible { sender: 1 }), Ok(())]
    );
    assert_eq!(a.neighbours().collect::<Vec<_>>(), [1, 2]);
    // Two ticks since it was last heard at (1.15, 0): 0.3 m of reach, 0.425 m allowed.
    assert_eq!(tick(&mut a, 3, &[(1, [1.55, 0.0, 0.0])]), [Ok(())]);
    assert_eq!(
        tick(&mut a, 4, &[(1, [1.55, 0.25, 0.0])]),
        [Err(InboxError::Implausible { sender: 1 })]
    );
}

#[test]
fn without_control_bounds_nothing_is_refused() {
    let mut ss = unicycle_ss(M, H, 1);
    ss.bounds = None;
    let mut a: Robot = Agent::new(Unicycle, unicycle_cost([2.0, 1.0]), config(ss)).unwrap();
    assert_eq!(tick(&mut a, 0, &[(1, [1.0, 0.0, 0.0])]), [Ok(())]);
    assert_eq!(tick(&mut a, 1, &[(1, [4.0, 0.0, 0.0])]), [Ok(())]);
}

#[test]
fn a_dubins_car_may_move_as_far_as_its_speed_and_acceleration_allow() {
    // State [x, y, theta, v]; controls [omega, a] within (3 rad/s, 2 m/s^2). At 1 m/s the reach
    // over one tick is 0.1 + 0.01 m: 0.1875 m allowed.
    let mut ss = SsConfig::new(M, H, 1, [0.8f32, 0.8]);
    ss.bounds = Some(dss_core::ControlBounds::symmetric([3.0, 2.0]));
    let mut config = AgentConfig::new(0, ss, DT);
    config.rounds = 1;
    config.neighbour_radius = 6.0;
    let cost = dss_core::TrackingCost::<f32, 4, 2, 0>::new(
        [0.8, 0.8, 0.0, 0.0],
        [10.0, 10.0, 0.0, 0.0],
        [0.1, 0.05],
        [2.0, 1.0, 0.0, 0.0],
    );
    let mut a: Agent<f32, Dubins, 4, 2, 0, 5, H, M> = Agent::new(Dubins, cost, config).unwrap();
    let mut step = |t: u32, x: [f32; 4]| {
        a.begin_tick(t, &[0.0; 4]).unwrap();
        let r = a.hear_state(1, &x);
        a.select_neighbours();
        r
    };
    assert_eq!(step(0, [1.0, 0.0, 0.0, 1.0]), Ok(()));
    assert_eq!(step(1, [1.18, 0.0, 0.0, 1.0]), Ok(()));
    assert_eq!(
        step(2, [1.6, 0.0, 0.0, 1.0]),
        Err(InboxError::Implausible { sender: 1 })
    );
}
