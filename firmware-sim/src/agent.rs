//! The firmware's distributed agents: their types, capacities and configuration.

use crate::reference::unicycle_cost;
use crate::scalar::c;
use dss_core::msg;
use dss_core::{ControlBounds, Scalar, Shape, SsConfig, Unicycle};

/// Message capacity of the reference agent: its largest block is H x NX = 60 values.
pub const AGENT_MSG_CAPACITY: usize = 64;
/// Message capacity of the paper-size agent: H x NX = 90 values.
pub const PAPER_MSG_CAPACITY: usize = 96;

/// The firmware agent: a unicycle with one obstacle slot, at most 4 neighbours, H = 20, M = 64.
pub type ReferenceAgent<S> = dss_core::Agent<S, Unicycle, 3, 2, 1, 5, 20, 64>;
/// The paper-size agent: a unicycle with one obstacle slot, at most 8 neighbours, H = 30,
/// M = 1024.
pub type PaperAgent<S> = dss_core::Agent<S, Unicycle, 3, 2, 1, 9, 30, 1024>;

/// ADMM rounds per tick of the firmware agents.
pub const ROUNDS: usize = 1;
/// SS iterations per ADMM round of the firmware agents.
pub const SS_ITERATIONS: usize = 2;
/// Control period in seconds (converted with [`Scalar::from_f64`]).
pub const DT: f32 = 0.02;
/// Seed of the agents' noise streams.
pub const AGENT_SEED: u64 = 7;

/// The firmware agents' configuration (id 1): [`ROUNDS`] ADMM round of [`SS_ITERATIONS`] SS
/// iterations per tick, Tsallis, M samples and horizon H, v in [-1.5, 1.5] m/s and omega in
/// [-3, 3] rad/s.
pub fn unicycle_config<S: Scalar, const H: usize, const M: usize>() -> dss_core::AgentConfig<S, 2> {
    let mut ss = SsConfig::new(M, H, SS_ITERATIONS, [c(0.8), c(0.8)]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([c(1.5), c(3.0)]));
    let mut config = dss_core::AgentConfig::new(1, ss, c(DT as f64));
    config.rounds = ROUNDS;
    config.seed = AGENT_SEED;
    config
}

/// Configures (or reboots) a firmware agent in place ([`dss_core::Agent::reset`]): id 1 at the
/// origin heading for (3, 0), the paper's unicycle weights, [`unicycle_config`]. The agent
/// itself is never built on the stack: the firmware keeps an
/// [`Agent::unconfigured`](dss_core::Agent::unconfigured) one in a `static`.
pub fn configure_agent<S: Scalar, const B: usize, const H: usize, const M: usize>(
    agent: &mut dss_core::Agent<S, Unicycle, 3, 2, 1, B, H, M>,
) -> Result<(), dss_core::ConfigError> {
    agent.reset(unicycle_cost(), unicycle_config::<S, H, M>())
}

/// The agent of this build: [`ReferenceAgent`], or [`PaperAgent`] with feature `paper-size`.
pub mod variant {
    /// Whether this is the paper-size build.
    const PAPER: bool = cfg!(feature = "paper-size");
    /// Name printed in the banner.
    pub const NAME: &str = if PAPER { "paper-size" } else { "reference" };
    /// Samples.
    pub const M: usize = if PAPER { 1024 } else { 64 };
    /// Horizon.
    pub const H: usize = if PAPER { 30 } else { 20 };
    /// Blocks: the agent and its K = B - 1 neighbours at most.
    pub const B: usize = if PAPER { 9 } else { 5 };
    /// Message capacity (values per block).
    pub const MSG_N: usize = if PAPER {
        super::PAPER_MSG_CAPACITY
    } else {
        super::AGENT_MSG_CAPACITY
    };
    /// Ticks run alone before the tick with phantom neighbours.
    pub const LONE_TICKS: u32 = if PAPER { 2 } else { 5 };
    /// The agent of this build: [`ReferenceAgent`](super::ReferenceAgent) or
    /// [`PaperAgent`](super::PaperAgent).
    pub type FirmwareAgent<S> = dss_core::Agent<S, dss_core::Unicycle, 3, 2, 1, B, H, M>;
}

pub use variant::FirmwareAgent;
use variant::MSG_N;

/// Neighbours of the measured tick: K = B - 1 phantom agents.
pub const PHANTOMS: usize = variant::B - 1;
/// Bytes of the largest COBS frame of this build (delimiter included).
pub const FRAME_CAP: usize = msg::max_encoded_cobs_len(MSG_N);
