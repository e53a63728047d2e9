//! Two robots that negotiate: the distributed tick (state out, neighbours, then per ADMM round
//! local update, copies out, global update, globals out, dual update) driven by
//! [`TickDriver`] for each agent, over an in-memory link that carries encoded frames:
//! `cargo run --release -p dss-core --example two_agents_admm`.
//!
//! Two unicycles swap places head-on, each planning with its own [`Agent`], in lock step as a
//! simulator runs them (`TickDriver::advance` to each exchange; `examples/robot.rs` shows the
//! other way, one blocking `run_tick` per robot on its own thread). It prints the phases of the
//! first tick in which the two are neighbours, with the frames each exchange carried. Everything
//! one robot learns of the other goes through bytes: the link encodes each message (postcard and a
//! CRC-32, [`msg::encode`]), the other side checks and decodes it ([`msg::decode`]) and hands
//! it to its agent behind a [`ReplayGuard`]. On a robot the link is your radio driver; the
//! driver and the agent are the same. `dss-core/tests/examples.rs` runs [`run`] and checks that
//! both arrive without touching.

use dss_core::msg::{self, max_encoded_len, Message};
use dss_core::{
    Agent, AgentConfig, ControlBounds, Dynamics, Inbox, InboxError, Link, Phase, ReplayGuard,
    Shape, SsConfig, TickDriver, TrackingCost, Unicycle,
};

/// Horizon (steps), samples, and the agent's blocks (itself and at most one neighbour).
const H: usize = 30;
const M: usize = 256;
const B: usize = 2;
/// Values a message carries at most: a horizon of states and controls.
const N: usize = H * (3 + 2);
/// The largest encoded frame of such a message.
const FRAME: usize = max_encoded_len(N);
const DT: f32 = 0.02;
const TICKS: u32 = 400;
const RADIUS: f32 = 0.1;

type Robot = Agent<f32, Unicycle, 3, 2, 0, B, H, M>;

/// One robot's end of the air: the frames it sent in this phase, the frames it received, the
/// guard that drops replays and duplicates, and what it refused.
struct MemoryLink {
    sent: Vec<Vec<u8>>,
    received: Vec<Vec<u8>>,
    guard: ReplayGuard<4>,
    refused: u32,
}

impl MemoryLink {
    fn new() -> Self {
        MemoryLink {
            sent: Vec::new(),
            received: Vec::new(),
            guard: ReplayGuard::new(),
            refused: 0,
        }
    }
}

/// Why sending failed: the message did not fit the frame buffer.
#[derive(Debug)]
struct FrameTooSmall;

impl Link<N> for MemoryLink {
    type Error = FrameTooSmall;

    fn send(&mut self, message: &Message<N>) -> Result<(), FrameTooSmall> {
        let mut frame = [0u8; FRAME];
        let len = msg::encode(message, &mut frame).map_err(|_| FrameTooSmall)?;
        self.sent.push(frame[..len].to_vec());
        Ok(())
    }

    /// A frame that fails its CRC or its checks is counted and dropped: the agent is unchanged.
    /// A copy meant for the other robot is normal on a shared channel.
    fn drain<I: Inbox>(&mut self, inbox: &mut I) -> Result<(), FrameTooSmall> {
        for frame in self.received.drain(..) {
            let heard = match msg::decode::<N>(&frame) {
                Ok(m) => matches!(
                    inbox.receive_guarded(&m, &mut self.guard),
                    Ok(()) | Err(InboxError::NotForMe { .. })
                ),
                Err(_) => false,
            };
            if !heard {
                self.refused += 1;
            }
        }
        Ok(())
    }
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Each robot's distance from its goal at the end (m).
    pub final_errors: [f32; 2],
    /// Least distance between the two robots' centres over the run (m).
    pub min_separation: f32,
    /// Frames each robot refused (none on this lossless link).
    pub refused: [u32; 2],
    /// Bytes sent over the run, both robots.
    pub bytes: usize,
    /// The exchanges of the first tick in which the robots were neighbours: the phase that sent
    /// and the frames it carried (both robots).
    pub first_shared_tick: Vec<(Phase, usize)>,
}

/// Robot `id` driving to `goal`: the paper's weights, Tsallis, 10 ADMM rounds of 2 SS
/// iterations a tick.
fn robot(id: u16, goal: [f32; 2]) -> Robot {
    let mut cost = TrackingCost::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [goal[0], goal[1], 0.0],
    );
    cost.agent_radius = RADIUS;
    let mut ss = SsConfig::new(M, H, 2, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
    let mut config = AgentConfig::new(id, ss, DT);
    config.rounds = 10;
    config.seed = 1;
    Robot::new(Unicycle, cost, config).expect("a valid agent")
}

/// The head-on swap: (0, 0) heading east and (3, 0) heading west, each to the other's start.
pub fn run() -> Outcome {
    let goals = [[3.0f32, 0.0], [0.0, 0.0]];
    let mut x = [[0.0f32, 0.0, 0.0], [3.0, 0.0, core::f32::consts::PI]];
    let mut robots = [robot(0, goals[0]), robot(1, goals[1])];
    let mut drivers = [TickDriver::<f32>::new(), TickDriver::new()];
    let mut links = [MemoryLink::new(), MemoryLink::new()];
    let (mut min_separation, mut bytes) = (f32::INFINITY, 0);
    let mut first_shared_tick = Vec::new();
    for tick in 0..TICKS {
        let mut exchanges = Vec::new();
        for i in 0..2 {
            drivers[i]
                .begin(&mut robots[i], &mut links[i], tick, &x[i])
                .expect("a finite state");
        }
        // Lock step: both robots run to the next exchange, then the air delivers.
        loop {
            let mut phase = Phase::Control;
            for i in 0..2 {
                phase = drivers[i]
                    .advance(&mut robots[i], &mut links[i])
                    .expect("a tick");
            }
            if phase == Phase::Control {
                break;
            }
            let [a, b] = &mut links;
            exchanges.push((phase, a.sent.len() + b.sent.len()));
            bytes += deliver(a, b) + deliver(b, a);
        }
        if first_shared_tick.is_empty() && robots[0].neighbours().count() > 0 {
            first_shared_tick = exchanges;
        }
        for i in 0..2 {
            x[i] = Unicycle.step(&x[i], &robots[i].control(), DT);
        }
        min_separation = min_separation.min((x[0][0] - x[1][0]).hypot(x[0][1] - x[1][1]));
    }
    let error = |i: usize| (x[i][0] - goals[i][0]).hypot(x[i][1] - goals[i][1]);
    Outcome {
        final_errors: [error(0), error(1)],
        min_separation,
        refused: [links[0].refused, links[1].refused],
        bytes,
        first_shared_tick,
    }
}

/// Moves what `from` sent to `to`'s receive queue; returns the bytes moved.
fn deliver(from: &mut MemoryLink, to: &mut MemoryLink) -> usize {
    let bytes = from.sent.iter().map(Vec::len).sum();
    to.received.append(&mut from.sent);
    bytes
}

#[allow(dead_code)] // `dss-core/tests/examples.rs` includes this file for `run`.
fn main() {
    let o = run();
    for (phase, frames) in &o.first_shared_tick {
        println!("{phase:?}: {frames} frames");
    }
    println!(
        "final distances to goal {:.3} m and {:.3} m, closest approach {:.3} m (contact at {:.2} m), \
         {} bytes over {} ticks, refused frames {:?}",
        o.final_errors[0],
        o.final_errors[1],
        o.min_separation,
        2.0 * RADIUS,
        o.bytes,
        TICKS,
        o.refused
    );
    if o.final_errors.iter().any(|&e| e > 0.15) || o.min_separation <= 2.0 * RADIUS {
        std::process::exit(1);
    }
}
