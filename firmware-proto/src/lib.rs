#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]
//! The UART protocol between the dss host (`dss firmware`, dss-host/src/firmware.rs) and a
//! firmware swarm agent (firmware-sim's feature `swarm`), one crate that both sides build.
//!
//! Both ways every UART frame is one [postcard] value, COBS-stuffed and ended by `0x00`
//! ([`encode`]; a receiver splits the stream with dss-core's
//! [`CobsAccumulator`](dss_core::msg::CobsAccumulator) and reads the frame with [`decode`]).
//! The host drives, the firmware answers; the order of a tick is dss-core's
//! ([`Phase::next`]), which both sides step through:
//!
//! | host sends | firmware does | firmware replies |
//! |---|---|---|
//! | [`Command::Init`] | configures its agent | [`Reply::Done`] |
//! | [`Command::Tick`] | begins the tick, runs it up to its next exchange | a [`Reply::Message`] per message it sent, then [`Reply::Done`] |
//! | [`Command::Message`] | hears a message (the radio's delivery) | nothing |
//! | [`Command::Exchanged`] | hears the phase named (it must be its next), runs up to its next exchange or the end | as for `Tick`; at the end [`Reply::Control`] |
//! | [`Command::Quit`] | prints its counters, exits 0 | [`Reply::Done`] |
//!
//! [`Reply::Error`] says why the firmware stops (it then exits 1). Agent messages travel
//! inside [`Command::Message`] and [`Reply::Message`] as dss-core frames
//! ([`dss_core::msg::encode`]: postcard and CRC-32), unchanged.
//!
//! The firmware agent is [`SwarmAgent`], with the capacities below; the host checks a scenario
//! against them before it starts the firmware.
//!
//! [postcard]: https://docs.rs/postcard

use dss_core::msg::{max_cobs_len, max_encoded_len, CobsWriter};
pub use dss_core::Phase;
use dss_core::{
    AgentConfig, ControlBounds, Encoding, Obstacle, Shape, SsConfig, TrackingCost, Unicycle,
};
use heapless::Vec;
use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

/// Obstacle capacity of the swarm agent (discs).
pub const OBSTACLES: usize = 4;
/// Neighbour capacity of the swarm agent.
pub const NEIGHBOURS: usize = 4;
/// Blocks of the swarm agent: itself and its neighbours.
pub const BLOCKS: usize = NEIGHBOURS + 1;
/// Horizon capacity.
pub const HORIZON: usize = 30;
/// Sample capacity.
pub const SAMPLES: usize = 256;
/// Message capacity: H x NX = 90 values.
pub const MSG_N: usize = 96;
/// Senders the firmware's replay guard holds (about 24 bytes each): the swarm agent hears at
/// most this many agents per tick.
pub const GUARD: usize = 16;
/// The firmware swarm agent: `f32`, unicycle, the capacities above.
pub type SwarmAgent = dss_core::Agent<f32, Unicycle, 3, 2, OBSTACLES, BLOCKS, HORIZON, SAMPLES>;

/// Largest agent message (a dss-core frame) inside a command or a reply.
pub const MAX_MESSAGE: usize = max_encoded_len(MSG_N);
/// Largest postcard value of a command or a reply: an [`Init`], or a message with its variant
/// and length (two varint bytes up to 16,383 bytes).
pub const MAX_VALUE: usize = 1 + if Init::POSTCARD_MAX_SIZE > MAX_MESSAGE + 2 {
    Init::POSTCARD_MAX_SIZE
} else {
    MAX_MESSAGE + 2
};
/// Largest frame on the UART: a value COBS-stuffed, with its delimiter.
pub const MAX_FRAME: usize = max_cobs_len(MAX_VALUE) + 1;

/// Everything the host sets for an agent (what `dss_host::swarm` sets for its own agents).
#[derive(Serialize, Deserialize, MaxSize, Clone, Debug, PartialEq)]
pub struct Init {
    /// The agent's id.
    pub id: u16,
    /// Samples M.
    pub samples: u16,
    /// Horizon H.
    pub horizon: u16,
    /// SS iterations per ADMM round.
    pub iterations: u16,
    /// ADMM rounds per tick.
    pub rounds: u16,
    /// Neighbours at most.
    pub max_neighbours: u16,
    /// Ticks a silent former neighbour is kept as an obstacle.
    pub silent_hold: u32,
    /// Shape function.
    pub shape: Shape<f32>,
    /// Messages quantised (`i16`) rather than plain `f32`.
    pub quantised: bool,
    /// Noise seed of the local updates.
    pub seed: u64,
    /// Control period (s).
    pub dt: f32,
    /// ADMM penalty on states.
    pub rho: f32,
    /// ADMM penalty on controls.
    pub mu: f32,
    /// Neighbour radius (m).
    pub neighbour_radius: f32,
    /// Agent radius (m).
    pub agent_radius: f32,
    /// Safety margin between agents (m).
    pub safety_margin: f32,
    /// State weights.
    pub q: [f32; 3],
    /// Terminal state weights.
    pub qf: [f32; 3],
    /// Control weights.
    pub r: [f32; 2],
    /// Reference control.
    pub u_ref: [f32; 2],
    /// The goal state.
    pub goal: [f32; 3],
    /// Sampling standard deviations.
    pub sigma: [f32; 2],
    /// Control lower bounds.
    pub lower: [f32; 2],
    /// Control upper bounds.
    pub upper: [f32; 2],
    /// Disc obstacles: centre x, centre y, radius.
    pub obstacles: Vec<[f32; 3], OBSTACLES>,
}

impl Init {
    /// The agent's configuration.
    pub fn agent_config(&self) -> AgentConfig<f32, 2> {
        let mut ss = SsConfig::new(
            self.samples as usize,
            self.horizon as usize,
            self.iterations as usize,
            self.sigma,
        );
        ss.shape = self.shape;
        ss.bounds = Some(ControlBounds {
            lower: self.lower,
            upper: self.upper,
        });
        let mut agent = AgentConfig::new(self.id, ss, self.dt);
        agent.rounds = self.rounds as usize;
        agent.rho = self.rho;
        agent.mu = self.mu;
        agent.neighbour_radius = self.neighbour_radius;
        agent.seed = self.seed;
        agent.safety_margin = self.safety_margin;
        agent.max_neighbours = self.max_neighbours as usize;
        agent.silent_hold = self.silent_hold;
        agent
    }

    /// The agent's tracking cost.
    pub fn cost(&self) -> TrackingCost<f32, 3, 2, OBSTACLES> {
        let mut cost = TrackingCost::new(self.q, self.qf, self.r, self.goal);
        cost.u_ref = self.u_ref;
        cost.agent_radius = self.agent_radius;
        for &[x, y, radius] in &self.obstacles {
            // `obstacles` holds at most OBSTACLES, the cost's capacity.
            let _ = cost.add_obstacle(Obstacle::Circle {
                center: [x, y],
                radius,
            });
        }
        cost
    }

    /// How the agent writes its messages.
    pub fn encoding(&self) -> Encoding {
        if self.quantised {
            Encoding::Quantised
        } else {
            Encoding::Plain
        }
    }
}

/// What the host tells a firmware agent.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub enum Command<'a> {
    /// Configure the agent.
    Init(Init),
    /// Begin tick `tick` from the true `state`.
    Tick {
        /// The tick.
        tick: u32,
        /// The robot's true state.
        state: [f32; 3],
    },
    /// A message the radio delivered to this agent (a dss-core frame).
    Message(&'a [u8]),
    /// The exchange is over: every message of it was delivered; `heard` is the phase that
    /// hears them, which must be the agent's next.
    Exchanged {
        /// The phase that hears the exchange.
        heard: Phase,
    },
    /// Print the counters and stop.
    Quit,
}

/// What a firmware agent answers.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub enum Reply<'a> {
    /// The command is done (after [`Command::Init`], [`Command::Quit`], and after the messages of
    /// a phase that sends).
    Done,
    /// A message the agent sends (a dss-core frame), for the radio.
    Message(&'a [u8]),
    /// The tick is over: the control to apply and the frames refused since the last one.
    Control {
        /// The control.
        control: [f32; 2],
        /// Frames refused (decoding, replay guard, inbox other than `NotForMe` and `Stale`).
        rejected: u32,
    },
    /// The firmware stops: why.
    Error(&'a str),
}

/// Writes `value` as one UART frame (postcard, COBS, `0x00`) into `buf`; returns its length.
/// The stuffing is dss-core's, the workspace's one COBS ([`CobsWriter`] as a postcard flavor).
pub fn encode<T: Serialize>(value: &T, buf: &mut [u8]) -> Result<usize, postcard::Error> {
    postcard::serialize_with_flavor(value, CobsWriter::new(buf))
}

/// Reads a value from one unstuffed frame (what a COBS accumulator yields).
pub fn decode<'a, T: Deserialize<'a>>(frame: &'a [u8]) -> Result<T, postcard::Error> {
    postcard::from_bytes(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::msg::{CobsAccumulator, CobsFeed};

    /// Encodes `value`, checks the frame, splits it off a stream as the receivers do and
    /// decodes it again.
    fn round_trip<'a, T>(
        value: &T,
        buf: &mut [u8; MAX_FRAME],
        acc: &'a mut CobsAccumulator<MAX_FRAME>,
    ) -> T
    where
        T: Serialize + Deserialize<'a>,
    {
        let n = encode(value, buf).expect("fits");
        assert_eq!(buf[n - 1], 0);
        assert!(buf[..n - 1].iter().all(|&b| b != 0));
        match acc.feed(&buf[..n]) {
            CobsFeed::Frame { frame, remaining } => {
                assert!(remaining.is_empty());
                decode::<T>(frame).expect("decodes")
            }
            _ => panic!("one whole frame"),
        }
    }

    #[test]
    fn the_largest_values_fit_a_frame_and_round_trip() {
        let mut obstacles = Vec::new();
        for k in 0..OBSTACLES {
            obstacles.push([k as f32, -1.0, f32::MAX]).unwrap();
        }
        let init = Init {
            id: u16::MAX,
            samples: u16::MAX,
            horizon: u16::MAX,
            iterations: u16::MAX,
            rounds: u16::MAX,
            max_neighbours: u16::MAX,
            silent_hold: u32::MAX,
            shape: Shape::Tsallis { q: 0.5, elite: 0.1 },
            quantised: true,
            seed: u64::MAX,
            q: [0.8; 3],
            qf: [10.0; 3],
            r: [0.1; 2],
            goal: [3.0; 3],
            lower: [-1.5; 2],
            upper: [1.5; 2],
            obstacles,
            // The rest (the step, the ADMM and neighbour settings, `u_ref`, `sigma`) as valid.
            ..valid_init()
        };
        let message = [0u8; MAX_MESSAGE];
        let heard = Phase::HearGlobals { round: u16::MAX };
        let commands = [
            Command::Init(init),
            Command::Tick {
                tick: u32::MAX,
                state: [f32::MAX; 3],
            },
            Command::Message(&message),
            Command::Exchanged { heard },
            Command::Quit,
        ];
        let replies = [
            Reply::Done,
            Reply::Message(&message),
            Reply::Control {
                control: [f32::MIN, f32::MAX],
                rejected: u32::MAX,
            },
            Reply::Error("unexpected command"),
        ];
        let mut buf = [0u8; MAX_FRAME];
        for c in &commands {
            let mut acc = CobsAccumulator::new();
            assert_eq!(&round_trip(c, &mut buf, &mut acc), c);
        }
        for r in &replies {
            let mut acc = CobsAccumulator::new();
            assert_eq!(&round_trip(r, &mut buf, &mut acc), r);
        }
    }

    /// A valid `Init`: a unicycle with one obstacle and the quick settings.
    fn valid_init() -> Init {
        Init {
            id: 2,
            samples: 64,
            horizon: 20,
            iterations: 2,
            rounds: 3,
            max_neighbours: 4,
            silent_hold: 5,
            shape: Shape::Mppi { eta: 1.0 },
            quantised: false,
            seed: 1,
            dt: 0.02,
            rho: 0.2,
            mu: 0.2,
            neighbour_radius: 2.0,
            agent_radius: 0.1,
            safety_margin: 0.05,
            q: [0.8, 0.8, 0.0],
            qf: [10.0, 10.0, 0.0],
            r: [0.1, 0.05],
            u_ref: [0.0; 2],
            goal: [3.0, 0.0, 0.0],
            sigma: [0.8; 2],
            lower: [-1.5, -3.0],
            upper: [1.5, 3.0],
            obstacles: Vec::from_slice(&[[1.5, 0.0, 0.4]]).unwrap(),
        }
    }

    #[test]
    fn the_init_configures_a_valid_agent() {
        let init = valid_init();
        let config = init.agent_config();
        assert_eq!((config.id, config.rounds, config.silent_hold), (2, 3, 5));
        assert_eq!(init.cost().obstacles().len(), 1);
        assert_eq!(init.encoding(), Encoding::Plain);
        SwarmAgent::new(Unicycle, init.cost(), config).expect("valid");
    }
}
