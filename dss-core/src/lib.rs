#![cfg_attr(not(any(test, feature = "host")), no_std)]
#![deny(unsafe_code)]
#![warn(missing_docs)]
//! # dss-core
//!
//! The agent core of *distributed stochastic search* (DSS) for multi-agent model predictive
//! control: `no_std`, allocation-free, generic over the number type ([`Scalar`]: `f32`, `f64`)
//! and over its dimensions and capacities (const generics).
//!
//! - [`dynamics`]: the [`Dynamics`] trait, [`Unicycle`], [`Dubins`], [`Quadcopter`];
//!   explicit Euler at a fixed `dt`.
//! - [`cost`]: quadratic tracking cost, circular and cylindrical obstacles with continuous
//!   (swept) collision checks, control bounds.
//! - [`noise`]: counter-based Gaussian streams keyed by (seed, agent, tick, round, iteration,
//!   sample).
//! - [`shape`]: the shape functions MPPI, Tsallis and CEM (hard and soft).
//! - [`ss`]: the stochastic search itself, streaming in two passes so that memory does not grow
//!   with `M x H`; [`isa`]: the instruction sets it is compiled for, chosen at run time.
//! - [`mpc`]: single-agent receding-horizon control on top of it.
//! - [`centralized`]: centralised control of a whole swarm ([`JointMpc`]), one search over the
//!   joint controls: the baseline of the distributed agent.
//! - [`admm`]: the ADMM agent core ([`Agent`]): neighbour copies, globals, duals, the three
//!   phases of a round as a step API driven by the caller, and the fallbacks for lost messages.
//! - [`msg`]: the wire messages (serde + postcard into caller buffers, CRC-32, COBS, MTU
//!   fragmentation and reassembly, `i16` quantisation), and [`wire`]: the agent's messages;
//! - [`tick`]: the phase order of a distributed tick, and the [`TickDriver`] that steps an
//!   agent through it over a [`Link`] (the runner's radio, UART or simulator queues);
//!   [`replay`]: the [`ReplayGuard`] that drops replayed and duplicate frames.
//!
//! The core never allocates, never panics on the data or configuration it is given (it returns
//! [`ConfigError`] or [`SolveError`]), and never calls out: time, seeds and measurements are
//! passed in.
//!
//! ```
//! use dss_core::{Mpc, NoiseKey, SsConfig, TrackingCost, Unicycle};
//!
//! let cost = TrackingCost::<f32, 3, 2, 0>::new([0.8, 0.8, 0.0], [10.0, 10.0, 0.0], [0.1, 0.05], [1.0, 0.0, 0.0]);
//! let config = SsConfig::new(64, 20, 2, [0.8, 0.8]);
//! let mut mpc = Mpc::<_, _, 3, 2, 0, 20, 64>::new(Unicycle, cost, 0.05, config).unwrap();
//! let mut x = [0.0f32; 3];
//! for tick in 0..60 {
//!     let key = NoiseKey { tick, ..NoiseKey::new(1) };
//!     let u = mpc.tick(&x, key).unwrap().control;
//!     x = dss_core::Dynamics::step(&Unicycle, &x, &u, 0.05);
//! }
//! assert!((x[0] - 1.0).abs() < 0.2 && x[1].abs() < 0.2);
//! ```

pub mod admm;
pub mod centralized;
pub mod cost;
pub mod dynamics;
pub mod error;
pub mod fixed;
pub mod interaction;
pub mod isa;
pub mod mpc;
pub mod msg;
pub mod noise;
pub mod replay;
pub mod scalar;
mod select;
pub mod shape;
pub mod ss;
pub mod sync;
pub mod tick;
pub mod wire;

pub use admm::{Agent, AgentConfig, Residual, Selection, Trajectory};
pub use centralized::JointMpc;
pub use cost::{ControlBounds, Obstacle, TrackingCost};
pub use dynamics::{Dubins, Dynamics, Quadcopter, System, Unicycle};
pub use error::{ConfigError, InboxError, SolveError, UnknownName};
pub use fixed::{Fix32, Fix64};
pub use interaction::Interaction;
pub use isa::Isa;
pub use mpc::{Mpc, SingleAgent, Solution};
pub use noise::{NoiseKey, NoiseStream};
pub use replay::{Proximity, ReplayGuard};
pub use scalar::Scalar;
pub use shape::{Shape, ShapeKind, ShapeParams};
pub use ss::{LaneScores, Rollout, Solver, SsConfig, SsStatus, Workspace, LANES};
pub use sync::{SyncEvent, TickSync};
pub use tick::{Inbox, Link, Participant, Phase, TickDriver, TickError, TickReport};
pub use wire::{Encoding, OutboxError};
