//! The robot-code example of dss-core's README (`dss-core/tests/readme.rs` checks that the
//! README shows this file's code verbatim), driven here by two robots swapping ends head-on over
//! an in-memory radio: `cargo run --release -p dss-core --example robot`.

// README example: begin
use dss_core::msg::{decode, encode, max_encoded_len, Message};
use dss_core::{Agent, Inbox, Link, Unicycle};

const N: usize = 96; // values per message: the largest block is H x NX = 90
const FRAME: usize = max_encoded_len(N);
type Robot = Agent<f32, Unicycle, 3, 2, 0, 5, 30, 256>; // 4 neighbours, H = 30, M = 256

/// Your radio: broadcast a frame; copy out the next frame heard in this phase, or `None`.
pub trait Radio {
    fn send(&mut self, frame: &[u8]);
    fn receive(&mut self, frame: &mut [u8; FRAME]) -> Option<usize>;
}

/// What the tick driver talks to: messages as frames (postcard, CRC-32) over your radio.
pub struct RadioLink<R>(pub R);

impl<R: Radio> Link<N> for RadioLink<R> {
    type Error = core::convert::Infallible;

    fn send(&mut self, msg: &Message<N>) -> Result<(), Self::Error> {
        let mut frame = [0u8; FRAME];
        let len = encode(msg, &mut frame).expect("sized by max_encoded_len");
        self.0.send(&frame[..len]);
        Ok(())
    }

    fn drain<I: Inbox>(&mut self, inbox: &mut I) -> Result<(), Self::Error> {
        let mut frame = [0u8; FRAME];
        while let Some(len) = self.0.receive(&mut frame) {
            if let Ok(msg) = decode::<N>(&frame[..len]) {
                let _ = inbox.receive(&msg); // a refused message changes nothing
            }
        }
        Ok(())
    }
}
// README example: end

use dss_core::{AgentConfig, ControlBounds, Dynamics, Shape, SsConfig, TickDriver, TrackingCost};
use std::sync::{Arc, Barrier, Mutex};

/// A lossless shared channel in lockstep phases: what one robot sends, every other robot hears
/// in the same phase (a robot's first `receive` of a phase waits until all have sent, its last
/// until all have listened).
struct Ether {
    me: usize,
    inboxes: Arc<Mutex<Vec<Vec<Vec<u8>>>>>,
    phase: Arc<Barrier>,
    listening: bool,
}

impl Radio for Ether {
    fn send(&mut self, frame: &[u8]) {
        let mut inboxes = self.inboxes.lock().expect("no robot panicked");
        for (to, inbox) in inboxes.iter_mut().enumerate() {
            if to != self.me {
                inbox.push(frame.to_vec());
            }
        }
    }

    fn receive(&mut self, frame: &mut [u8; FRAME]) -> Option<usize> {
        if !self.listening {
            self.phase.wait();
            self.listening = true;
        }
        let heard = self.inboxes.lock().expect("no robot panicked")[self.me].pop();
        let Some(heard) = heard else {
            self.listening = false;
            self.phase.wait();
            return None;
        };
        frame[..heard.len()].copy_from_slice(&heard);
        Some(heard.len())
    }
}

fn robot(id: u16, goal: [f32; 2]) -> Robot {
    let mut ss = SsConfig::new(256, 30, 2, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
    let goal = [goal[0], goal[1], 0.0];
    let mut cost = TrackingCost::new([0.8, 0.8, 0.0], [10.0, 10.0, 0.0], [0.1, 0.05], goal);
    cost.agent_radius = 0.1;
    let mut config = AgentConfig::new(id, ss, 0.02);
    config.rounds = 10;
    config.seed = 1;
    Agent::new(Unicycle, cost, config).expect("a valid configuration")
}

/// Two robots swap ends head-on, 3 m apart, each on its own thread as on its own board.
fn main() {
    let starts = [[-1.5f32, 0.0, 0.0], [1.5, 0.0, core::f32::consts::PI]];
    let inboxes = Arc::new(Mutex::new(vec![Vec::new(); 2]));
    let phase = Arc::new(Barrier::new(2));
    let threads: Vec<_> = (0..2)
        .map(|me| {
            let radio = Ether {
                me,
                inboxes: inboxes.clone(),
                phase: phase.clone(),
                listening: false,
            };
            let mut x = starts[me];
            std::thread::spawn(move || {
                let mut robot = robot(me as u16, [-x[0], x[1]]);
                let mut link = RadioLink(radio);
                let mut driver = TickDriver::new();
                let mut path = vec![x];
                for tick in 0..400 {
                    // Once per control period: plan with the neighbours, apply the control.
                    let control = driver.run_tick(&mut robot, &mut link, tick, &x);
                    x = Unicycle.step(&x, &control.expect("phases in order"), 0.02);
                    path.push(x);
                }
                path
            })
        })
        .collect();
    let paths: Vec<Vec<[f32; 3]>> = threads
        .into_iter()
        .map(|t| t.join().expect("ran"))
        .collect();
    let gap = |k: usize| (paths[0][k][0] - paths[1][k][0]).hypot(paths[0][k][1] - paths[1][k][1]);
    let closest = (0..paths[0].len()).map(gap).fold(f32::INFINITY, f32::min);
    let end = |i: usize| paths[i].last().map(|x| [x[0], x[1]]).expect("a path");
    println!(
        "ends at {:?} and {:?}; closest approach {closest:.2} m",
        end(0),
        end(1)
    );
    assert!(closest > 0.2, "the robots (radius 0.1 m) touched");
}
