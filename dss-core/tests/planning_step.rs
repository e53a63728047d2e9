//! A planning step longer than the control period (`AgentConfig::ticks_per_step`): the agent
//! plans every tick, its plan advances one step every `ticks_per_step` ticks.

mod common;

use common::{unicycle_cost, unicycle_ss};
use dss_core::{Agent, AgentConfig, ConfigError, Unicycle};

const H: usize = 10;
const M: usize = 32;
type Lone = Agent<f32, Unicycle, 3, 2, 0, 2, H, M>;

fn agent(ticks_per_step: u32) -> Result<Lone, ConfigError> {
    let mut config = AgentConfig::new(0, unicycle_ss(M, H, 2), 0.1);
    config.rounds = 1;
    config.ticks_per_step = ticks_per_step;
    config.seed = 7;
    Agent::new(Unicycle, unicycle_cost([2.0, 1.0]), config)
}

fn plan(a: &Lone) -> Vec<[f32; 2]> {
    a.plan().to_vec()
}

/// An agent with `ticks_per_step` that has planned at tick 0, and its plan.
fn planned(ticks_per_step: u32) -> (Lone, Vec<[f32; 2]>) {
    let mut a = agent(ticks_per_step).unwrap();
    a.begin_tick(0, &X).unwrap();
    a.local_update(0).unwrap();
    let solved = plan(&a);
    (a, solved)
}

/// Where the agent stands, every tick.
const X: [f32; 3] = [0.0; 3];

#[test]
fn the_plan_shifts_once_per_planning_step() {
    let (mut a, solved) = planned(3);
    // Ticks 1 and 2 are inside the first planning step: no shift.
    a.begin_tick(1, &X).unwrap();
    assert_eq!(plan(&a), solved);
    a.begin_tick(2, &X).unwrap();
    assert_eq!(plan(&a), solved);
    // Tick 3 starts the second step: the plan moves up by one.
    a.begin_tick(3, &X).unwrap();
    assert_eq!(plan(&a)[..H - 1], solved[1..]);
}

#[test]
fn one_tick_per_step_shifts_every_tick() {
    let (mut a, solved) = planned(1);
    a.begin_tick(1, &X).unwrap();
    assert_eq!(plan(&a)[..H - 1], solved[1..]);
}

#[test]
fn zero_ticks_per_step_is_refused() {
    assert!(matches!(
        agent(0),
        Err(ConfigError::NotPositive {
            field: "ticks_per_step"
        })
    ));
}
