//! A planning step longer than the control period (`AgentConfig::ticks_per_step`): the agent
//! plans every tick, its plan advances one step every `ticks_per_step` ticks.

use dss_core::{
    Agent, AgentConfig, ConfigError, ControlBounds, Shape, SsConfig, TrackingCost, Unicycle,
};

const H: usize = 10;
const M: usize = 32;
type Lone = Agent<f32, Unicycle, 3, 2, 0, 2, H, M>;

fn agent(ticks_per_step: u32) -> Result<Lone, ConfigError> {
    let mut ss = SsConfig::new(M, H, 2, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
    let mut config = AgentConfig::new(0, ss, 0.1);
    config.rounds = 1;
    config.ticks_per_step = ticks_per_step;
    config.seed = 7;
    let cost = TrackingCost::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [2.0, 1.0, 0.0],
    );
    Agent::new(Unicycle, cost, config)
}

fn plan(a: &Lone) -> Vec<[f32; 2]> {
    a.plan().to_vec()
}

#[test]
fn the_plan_shifts_once_per_planning_step() {
    let mut a = agent(3).unwrap();
    let x = [0.0f32; 3];
    a.begin_tick(0, &x).unwrap();
    a.local_update(0).unwrap();
    let solved = plan(&a);
    // Ticks 1 and 2 are inside the first planning step: no shift.
    a.begin_tick(1, &x).unwrap();
    assert_eq!(plan(&a), solved);
    a.begin_tick(2, &x).unwrap();
    assert_eq!(plan(&a), solved);
    // Tick 3 starts the second step: the plan moves up by one.
    a.begin_tick(3, &x).unwrap();
    assert_eq!(plan(&a)[..H - 1], solved[1..]);
}

#[test]
fn one_tick_per_step_shifts_every_tick() {
    let mut a = agent(1).unwrap();
    let x = [0.0f32; 3];
    a.begin_tick(0, &x).unwrap();
    a.local_update(0).unwrap();
    let solved = plan(&a);
    a.begin_tick(1, &x).unwrap();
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
