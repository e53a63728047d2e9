#![no_std]
#![deny(unsafe_code)]
//! The agent core as microcontroller firmware.
//!
//! For now this crate holds the firmware's reference problem, a fixed and seeded single-agent
//! MPC solve, and a binary that runs it on the host (printing the plan) or links it for a bare
//! microcontroller target (no `std`, no allocator: linking there proves that dss-core needs
//! neither). The QEMU runs, the UART link and the footprint checks build on this.

use dss_core::{NoiseKey, Obstacle, Shape, SingleAgent, Solver, SsConfig, TrackingCost, Unicycle};

/// Horizon of the reference problem (the paper's T_MPC).
pub const HORIZON: usize = 30;
/// Samples of the reference problem (the paper's M).
pub const SAMPLES: usize = 1024;

/// The reference problem's solver type: unicycle controls, one block.
pub type ReferenceSolver = Solver<f32, 2, 1, HORIZON, SAMPLES>;

/// Solves the reference problem (a unicycle at the origin, goal (3, 0), a disc obstacle at
/// (1.5, 0.05) of radius 0.4, paper weights, Tsallis, 2 SS iterations, seed 7) into `solver`'s
/// plan. Deterministic: the same bits on every target.
pub fn solve_reference(solver: &mut ReferenceSolver) -> Result<(), dss_core::SolveError> {
    let mut cost = TrackingCost::<f32, 3, 2, 1>::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [3.0, 0.0, 0.0],
    );
    cost.agent_radius = 0.1;
    // Capacity 1 holds the one obstacle.
    let _ = cost.add_obstacle(Obstacle::Circle {
        center: [1.5, 0.05],
        radius: 0.4,
    });
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: 0.02,
        x0: [0.0, 0.0, 0.0],
    };
    solver.reset([0.0, 0.0]);
    solver.solve(&problem, NoiseKey::new(7)).map(|_| ())
}

/// The reference solver's configuration.
pub fn reference_config() -> SsConfig<f32, 2> {
    let mut config = SsConfig::new(SAMPLES, HORIZON, 2, [0.8, 0.8]);
    config.shape = Shape::tsallis_default();
    config
}

/// Message capacity of the reference agent: its largest block is H x NX = 60 values.
pub const AGENT_MSG_CAPACITY: usize = 64;

/// The firmware agent: a unicycle with one obstacle slot, at most 4 neighbours, H = 20, M = 64.
pub type ReferenceAgent = dss_core::Agent<f32, Unicycle, 3, 2, 1, 5, 20, 64>;

/// A reference agent at the origin heading for (3, 0), 4 ADMM rounds of 1 SS iteration.
pub fn reference_agent() -> Result<ReferenceAgent, dss_core::ConfigError> {
    let cost = TrackingCost::<f32, 3, 2, 1>::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [3.0, 0.0, 0.0],
    );
    let mut ss = SsConfig::new(64, 20, 1, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    let mut config = dss_core::AgentConfig::new(1, ss, 0.02);
    config.rounds = 4;
    dss_core::Agent::new(Unicycle, cost, config)
}

/// One distributed tick of the agent alone (no neighbour heard): discovery, the ADMM rounds,
/// and its global message encoded (postcard + CRC) into `frame`. Returns the frame length.
pub fn agent_tick(
    agent: &mut ReferenceAgent,
    tick: u32,
    frame: &mut [u8],
) -> Result<usize, &'static str> {
    agent
        .begin_tick(tick, &[0.0, 0.0, 0.0])
        .map_err(|_| "state")?;
    agent.select_neighbours();
    for round in 0..agent.config().rounds as u16 {
        agent.local_update(round, 7).map_err(|_| "solve")?;
        agent.global_update();
        agent.dual_update();
    }
    let msg = agent
        .global_message::<AGENT_MSG_CAPACITY>(dss_core::Encoding::Plain)
        .map_err(|_| "outbox")?;
    dss_core::msg::encode(&msg, frame).map_err(|_| "encode")
}
