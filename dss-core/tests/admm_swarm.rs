//! ADMM consensus on small unicycle swarms: direct delivery, over a seeded radio (encoded,
//! fragmented, reassembled), quantised, lossy; and the agent's inbox checks.

mod common;

use common::{
    head_on, pair_collisions, unicycle_cost, unicycle_ss, AGENT_RADIUS, SWARM_DT,
    SWARM_HORIZON as H, SWARM_TICKS as TICKS, SWARM_TOLERANCE,
};
use dss_core::cost::segment_enters_ball;
use dss_core::msg::{
    decode, encode, fragment, fragment_count, max_encoded_len, Message, Reassembler,
};
use dss_core::noise::mix64;
use dss_core::{
    Agent, AgentConfig, Dynamics, Encoding, Inbox, InboxError, Link, Mpc, NoiseKey, Phase,
    SolveError, SsConfig, TickDriver, TickError, TrackingCost, Unicycle,
};

const M: usize = 256;
/// One own block plus at most three neighbours.
const B: usize = 4;
/// ADMM rounds per tick (the paper uses 50; 10 suffice for two to four agents).
const ROUNDS: usize = 10;
const DT: f32 = SWARM_DT as f32;
const RADIUS: f32 = AGENT_RADIUS as f32;
const TOLERANCE: f32 = SWARM_TOLERANCE as f32;

type UnicycleAgent = Agent<f32, Unicycle, 3, 2, 0, B, H, M>;

fn ss_config() -> SsConfig<f32, 2> {
    unicycle_ss(M, H, 2)
}

fn cost(goal: [f32; 2]) -> TrackingCost<f32, 3, 2, 0> {
    let mut cost = unicycle_cost(goal);
    cost.agent_radius = RADIUS;
    cost
}

/// Agent `id` driving to `goal` with the test settings and the changes `edit` makes to them.
fn agent(id: u16, goal: [f32; 2], edit: impl FnOnce(&mut AgentConfig<f32, 2>)) -> UnicycleAgent {
    let mut config = AgentConfig::new(id, ss_config(), DT);
    edit(&mut config);
    UnicycleAgent::new(Unicycle, cost(goal), config).expect("valid agent")
}

struct Outcome {
    /// Executed positions of every agent, tick by tick.
    positions: Vec<Vec<[f32; 3]>>,
    collisions: u32,
    final_errors: Vec<f32>,
    /// State part of the primal residual (summed over agents), every round of the first tick
    /// after agents became neighbours.
    residuals: Vec<f32>,
}

/// Each agent's distance from its goal at `x`.
fn final_errors(x: &[[f32; 3]], goals: &[[f32; 2]]) -> Vec<f32> {
    x.iter()
        .zip(goals)
        .map(|(p, g)| ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt())
        .collect()
}

impl Outcome {
    /// Asserts that every agent ended within [`TOLERANCE`] of its goal.
    fn assert_arrived(&self) {
        for e in &self.final_errors {
            assert!(*e < TOLERANCE, "final errors {:?}", self.final_errors);
        }
    }
}

/// The head-on swap (seed `seed`) over the seeded radio.
fn head_on_over_radio(seed: u64, mtu: usize, encoding: Encoding, loss: f64) -> Outcome {
    let (starts, goals) = head_on();
    let radio = Delivery::Radio {
        mtu,
        encoding,
        loss,
    };
    run_dss_with(&starts, &goals, ROUNDS, seed, radio)
}

/// How messages travel between the agents.
#[derive(Clone, Copy)]
enum Delivery {
    /// Straight into the inboxes, no bytes.
    Direct,
    /// Encoded, CRC'd, fragmented to `mtu`, each fragment lost with probability `loss`
    /// (seeded), reassembled and decoded by every other agent.
    Radio {
        mtu: usize,
        encoding: Encoding,
        loss: f64,
    },
}

/// Message capacity: the largest block is H x NX = 90 values.
const N: usize = 96;
const FRAME: usize = max_encoded_len(N);

/// The seeded radio of these tests: every frame goes to every other agent.
struct Air {
    mtu: usize,
    loss: f64,
    draws: u64,
    seed: u64,
    rx: Vec<Reassembler<8, FRAME>>,
    delivered: u32,
    lost: u32,
}

impl Air {
    fn new(agents: usize, mtu: usize, loss: f64, seed: u64) -> Self {
        Self {
            mtu,
            loss,
            draws: 0,
            seed,
            rx: (0..agents).map(|_| Reassembler::new()).collect(),
            delivered: 0,
            lost: 0,
        }
    }

    fn lose(&mut self) -> bool {
        self.draws += 1;
        let u = (mix64(self.seed ^ self.draws.wrapping_mul(0x9E37_79B9_7F4A_7C15)) >> 11) as f64
            / (1u64 << 53) as f64;
        u < self.loss
    }

    /// Sends `msg` from `from` to every other agent; returns what each one decoded.
    fn broadcast(&mut self, from: usize, msg: &Message<N>) -> Vec<(usize, Message<N>)> {
        let mut frame = [0u8; FRAME];
        let len = encode(msg, &mut frame).expect("fits");
        let count = fragment_count(len, self.mtu).expect("mtu");
        let mut out = Vec::new();
        let mut air = [0u8; 256];
        for to in 0..self.rx.len() {
            if to == from {
                continue;
            }
            for index in 0..count {
                let n = fragment(
                    &frame[..len],
                    from as u16,
                    msg.header.seq as u16,
                    self.mtu,
                    index,
                    &mut air,
                )
                .expect("fragment");
                if self.lose() {
                    self.lost += 1;
                    continue;
                }
                if let Some(done) = self.rx[to].push(&air[..n]).expect("well-formed fragment") {
                    out.push((to, decode::<N>(done).expect("intact frame")));
                    self.delivered += 1;
                }
            }
        }
        out
    }
}

/// One agent's end of the test channel: what it sent in this phase, what it has heard.
struct TestLink {
    encoding: Encoding,
    outbox: Vec<Message<N>>,
    inbox: Vec<Message<N>>,
}

impl TestLink {
    fn new(encoding: Encoding) -> Self {
        TestLink {
            encoding,
            outbox: Vec::new(),
            inbox: Vec::new(),
        }
    }
}

impl Link<N> for TestLink {
    type Error = InboxError;

    fn encoding(&self) -> Encoding {
        self.encoding
    }

    fn send(&mut self, msg: &Message<N>) -> Result<(), InboxError> {
        self.outbox.push(msg.clone());
        Ok(())
    }

    /// Copies for someone else are normal on a shared channel; any other refusal fails the run.
    fn drain<I: Inbox>(&mut self, inbox: &mut I) -> Result<(), InboxError> {
        for msg in self.inbox.drain(..) {
            match inbox.receive(&msg) {
                Ok(()) | Err(InboxError::NotForMe { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

fn run_dss(starts: &[[f32; 3]], goals: &[[f32; 2]], rounds: usize, seed: u64) -> Outcome {
    run_dss_with(starts, goals, rounds, seed, Delivery::Direct)
}

fn run_dss_with(
    starts: &[[f32; 3]],
    goals: &[[f32; 2]],
    rounds: usize,
    seed: u64,
    delivery: Delivery,
) -> Outcome {
    run_dss_configured(starts, goals, delivery, |c| {
        c.rounds = rounds;
        c.seed = seed;
    })
}

/// The swarm of `starts` and `goals`, every agent configured by `edit`, over `delivery`.
fn run_dss_configured(
    starts: &[[f32; 3]],
    goals: &[[f32; 2]],
    delivery: Delivery,
    edit: impl Fn(&mut AgentConfig<f32, 2>),
) -> Outcome {
    let mut agents: Vec<UnicycleAgent> = goals
        .iter()
        .enumerate()
        .map(|(i, goal)| agent(i as u16, *goal, &edit))
        .collect();
    let mut air = match delivery {
        Delivery::Direct => None,
        Delivery::Radio { mtu, loss, .. } => {
            Some(Air::new(agents.len(), mtu, loss, agents[0].config().seed))
        }
    };
    let encoding = match delivery {
        Delivery::Direct => Encoding::Plain,
        Delivery::Radio { encoding, .. } => encoding,
    };
    let mut drivers = vec![TickDriver::<f32>::new(); agents.len()];
    let mut links: Vec<TestLink> = agents.iter().map(|_| TestLink::new(encoding)).collect();
    let mut x: Vec<[f32; 3]> = starts.to_vec();
    let mut positions = vec![x.clone()];
    let mut collisions = 0;
    let mut residuals = Vec::new();
    for tick in 0..TICKS {
        for (i, s) in x.iter().enumerate() {
            drivers[i]
                .begin(&mut agents[i], &mut links[i], tick, s)
                .expect("finite");
        }
        // Lock step: every agent runs the same phase, the channel delivers after each send.
        let mut tick_residuals = Vec::new();
        loop {
            let mut phases = Vec::new();
            for i in 0..agents.len() {
                phases.push(
                    drivers[i]
                        .step(&mut agents[i], &mut links[i])
                        .expect("tick"),
                );
            }
            let phase = phases[0];
            assert!(phases.iter().all(|p| *p == phase));
            match phase {
                Phase::Local { .. } => {
                    for d in &drivers {
                        assert!(matches!(d.report().local, Some(Ok(_))), "finite");
                    }
                }
                Phase::Dual { .. } => tick_residuals.push(
                    drivers
                        .iter()
                        .map(|d| d.report().residual.expect("dual").states)
                        .sum::<f32>(),
                ),
                Phase::Control => break,
                p if p.awaits_exchange() => exchange(&mut links, &mut air),
                _ => {}
            }
        }
        if residuals.is_empty() && agents.iter().any(|a| a.neighbours().count() > 0) && tick > 0 {
            residuals = tick_residuals;
        }
        let next: Vec<[f32; 3]> = agents
            .iter()
            .zip(&x)
            .map(|(a, s)| {
                let u = a.control();
                assert!(u.iter().all(|v| v.is_finite()));
                Unicycle.step(s, &u, DT)
            })
            .collect();
        collisions += pair_collisions(&x, &next, RADIUS);
        x = next;
        positions.push(x.clone());
    }
    let final_errors = final_errors(&x, goals);
    Outcome {
        positions,
        collisions,
        final_errors,
        residuals,
    }
}

/// Delivers one phase's messages, in the senders' order: straight to every other agent, or
/// over the air.
fn exchange(links: &mut [TestLink], air: &mut Option<Air>) {
    for from in 0..links.len() {
        for msg in std::mem::take(&mut links[from].outbox) {
            match air {
                None => {
                    for (to, link) in links.iter_mut().enumerate() {
                        if to != from {
                            link.inbox.push(msg.clone());
                        }
                    }
                }
                Some(air) => {
                    for (to, decoded) in air.broadcast(from, &msg) {
                        links[to].inbox.push(decoded);
                    }
                }
            }
        }
    }
}

/// The same agents, each planning alone with no knowledge of the others.
fn run_alone(starts: &[[f32; 3]], goals: &[[f32; 2]], seed: u64) -> Outcome {
    let mut ss = ss_config();
    ss.iterations = 4;
    let mut mpcs: Vec<Mpc<f32, Unicycle, 3, 2, 0, H, M>> = goals
        .iter()
        .map(|g| Mpc::new(Unicycle, cost(*g), DT, ss).expect("valid"))
        .collect();
    let mut x: Vec<[f32; 3]> = starts.to_vec();
    let mut collisions = 0;
    for tick in 0..TICKS {
        let next: Vec<[f32; 3]> = mpcs
            .iter_mut()
            .zip(&x)
            .enumerate()
            .map(|(i, (m, s))| {
                let key = NoiseKey {
                    agent: i as u32,
                    tick,
                    ..NoiseKey::new(seed)
                };
                Unicycle.step(s, &m.tick(s, key).expect("finite").control, DT)
            })
            .collect();
        collisions += pair_collisions(&x, &next, RADIUS);
        x = next;
    }
    let final_errors = final_errors(&x, goals);
    Outcome {
        positions: Vec::new(),
        collisions,
        final_errors,
        residuals: Vec::new(),
    }
}

/// Asserts that the agents planning alone (seed `seed`) collide, `why`.
fn assert_alone_collides(starts: &[[f32; 3]], goals: &[[f32; 2]], seed: u64, why: &str) {
    let alone = run_alone(starts, goals, seed);
    assert!(alone.collisions > 0, "planning alone, {why}");
}

/// A four-way intersection with right-hand lanes 0.4 m apart: every east-west agent's path
/// crosses both north-south paths, and the starts are staggered by 0.2 m so that they reach the
/// crossings close together (a head-on meeting of all four in one point deadlocks any
/// short-horizon planner and is not what this tests).
fn crossing() -> (Vec<[f32; 3]>, Vec<[f32; 2]>) {
    use core::f32::consts::{FRAC_PI_2, PI};
    (
        vec![
            [-1.5, 0.2, 0.0],
            [1.7, -0.2, PI],
            [-0.2, -1.9, FRAC_PI_2],
            [0.2, 2.1, -FRAC_PI_2],
        ],
        vec![[1.5, 0.2], [-1.7, -0.2], [-0.2, 1.9], [0.2, -2.1]],
    )
}

#[test]
fn head_on_swap_consensus_avoids_what_planning_alone_hits() {
    let (starts, goals) = head_on();
    assert_alone_collides(&starts, &goals, 1, "the two must meet head-on");
    let dss = run_dss(&starts, &goals, ROUNDS, 1);
    assert_eq!(dss.collisions, 0, "with consensus: no collision");
    dss.assert_arrived();
}

#[test]
fn four_agent_crossing_consensus_avoids_what_planning_alone_hits() {
    let (starts, goals) = crossing();
    assert_alone_collides(&starts, &goals, 2, "they meet in the middle");
    // The method as published. Two seeds. Collision-free held on every seed tried (1-6, two
    // noise generators); where the agents end is seed luck for one of them: with the 0.6 s
    // look-ahead the first east-west agent, last through the crossing, ends 0.06-0.40 m from its
    // goal, so the goal check asks three of the four. With the dss method's look-ahead all four
    // arrive (the next test).
    for seed in [1, 2] {
        let dss = run_dss(&starts, &goals, ROUNDS, seed);
        assert_eq!(
            dss.collisions, 0,
            "seed {seed}, with consensus: no collision"
        );
        let arrived = dss.final_errors.iter().filter(|e| **e < TOLERANCE).count();
        assert!(
            arrived >= 3,
            "seed {seed}: final errors {:?}",
            dss.final_errors
        );
    }
}

/// The four-way crossing with the dss method's settings for the unicycle (`plan_dt = 0.1`, a
/// 3 s look-ahead, `avoid_globals`, `escape_contacts`; docs/interaction.md): no collision and
/// all four agents within the tolerance. Measured on seeds 1-6 (2026-12-17): final errors at most
/// 0.083 m, no collision; the paper's settings leave the first east-west agent 0.09-0.39 m short
/// on the same seeds.
#[cfg(feature = "interaction")]
#[test]
fn four_agent_crossing_all_arrive_with_the_method() {
    let (starts, goals) = crossing();
    for seed in [1, 2] {
        let dss = run_dss_configured(&starts, &goals, Delivery::Direct, |c| {
            c.rounds = ROUNDS;
            c.seed = seed;
            c.ticks_per_step = 5;
            c.avoid_globals = true;
            c.escape_contacts = true;
        });
        assert_eq!(dss.collisions, 0, "seed {seed}: collided");
        dss.assert_arrived();
    }
}

#[test]
fn primal_residual_falls_over_the_rounds_of_a_tick() {
    let (starts, goals) = head_on();
    let dss = run_dss(&starts, &goals, ROUNDS, 3);
    let r = &dss.residuals;
    assert_eq!(r.len(), ROUNDS);
    eprintln!("state residual (m) over the rounds of the first shared tick: {r:?}");
    assert!(r[0] > 0.0);
    assert!(r[r.len() - 1] < 0.5 * r[0], "residuals {r:?}");
}

#[test]
fn over_the_air_plain_is_bit_identical_to_direct_delivery() {
    let (starts, goals) = head_on();
    let direct = run_dss(&starts, &goals, ROUNDS, 1);
    let radio = head_on_over_radio(1, 127, Encoding::Plain, 0.0);
    assert_eq!(direct.positions, radio.positions);
}

#[test]
fn quantised_messages_over_a_32_byte_radio_still_swap_safely() {
    let out = head_on_over_radio(1, 32, Encoding::Quantised, 0.0);
    assert_eq!(out.collisions, 0);
    out.assert_arrived();
}

#[test]
fn lost_fragments_degrade_but_never_stall_the_swarm() {
    // 20 % of fragments lost: most multi-fragment messages never complete. Every agent keeps
    // planning (finite controls every tick, asserted inside the run) and the run ends.
    let out = head_on_over_radio(4, 127, Encoding::Plain, 0.2);
    assert_eq!(out.positions.len(), TICKS as usize + 1);
    eprintln!(
        "20 % fragment loss: collisions {}, final errors {:?}",
        out.collisions, out.final_errors
    );
    for e in &out.final_errors {
        assert!(e.is_finite());
    }
    // Neighbours whose state is lost stay in the neighbourhood at their predicted state, so the
    // swap stays collision-free.
    assert_eq!(out.collisions, 0);
}

#[test]
fn copies_age_out_after_max_age_ticks() {
    let mut a = agent(0, [3.0, 0.0], |c| {
        c.max_age = 2;
        c.seed = 1;
    });
    let mut b = agent(1, [0.0, 0.0], |c| c.seed = 1);
    let (xa, xb) = ([0.0f32, 0.0, 0.0], [1.0f32, 0.0, core::f32::consts::PI]);
    // Tick 0: b holds a copy of a and sends it.
    a.begin_tick(0, &xa).unwrap();
    b.begin_tick(0, &xb).unwrap();
    b.hear_state(0, &xa).unwrap();
    b.select_neighbours();
    b.local_update(0).unwrap();
    let (x0, u) = b.copy(0).expect("a is b's neighbour");
    a.hear_copy(1, &x0, u).unwrap();
    assert_eq!(a.global_update().1, 1, "the fresh copy enters the mean");
    // Ticks 1 and 2: nothing arrives, the last copy stands in; from tick 3 on it is dropped.
    for (tick, expected) in [(1, 1), (2, 1), (3, 0), (4, 0)] {
        a.begin_tick(tick, &xa).unwrap();
        a.select_neighbours();
        a.local_update(0).unwrap();
        assert_eq!(a.global_update().1, expected, "tick {tick}");
        assert!(a.control().iter().all(|v| v.is_finite()));
    }
}

#[test]
fn a_neighbour_gone_silent_is_an_obstacle_at_its_last_heard_position() {
    // a drives along the x axis to (3, 0); b was heard at (1, 0) (in a's way), then fell silent.
    let mut a = agent(0, [3.0, 0.0], |c| {
        c.max_age = 2;
        c.silent_hold = 50;
        c.seed = 7;
    });
    let xb = [1.0f32, 0.0, core::f32::consts::PI];
    let mut x = [0.0f32, 0.0, 0.0];
    let mut min_gap = f32::INFINITY;
    for tick in 0..200u32 {
        a.begin_tick(tick, &x).unwrap();
        if tick == 0 {
            a.hear_state(1, &xb).unwrap();
        }
        a.select_neighbours();
        let silent: Vec<_> = a.silent().collect();
        match tick {
            0..=2 => assert!(
                silent.is_empty(),
                "tick {tick}: still a neighbour (predicted)"
            ),
            // Last heard at tick 0, held while at most silent_hold = 50 ticks old.
            3..=50 => assert_eq!(silent, [(1, [1.0, 0.0, 0.0])], "tick {tick}"),
            _ => assert!(silent.is_empty(), "tick {tick}: released after silent_hold"),
        }
        if tick <= 50 {
            for round in 0..ROUNDS as u16 {
                a.local_update(round).unwrap();
                a.global_update();
                a.dual_update();
            }
        } else {
            break;
        }
        let before = x;
        x = Unicycle.step(&x, &a.control(), DT);
        let gap = if segment_enters_ball(
            &[before[0], before[1]],
            &[x[0], x[1]],
            &[xb[0], xb[1]],
            2.0 * RADIUS,
        ) {
            0.0
        } else {
            ((x[0] - xb[0]).powi(2) + (x[1] - xb[1]).powi(2)).sqrt()
        };
        min_gap = min_gap.min(gap);
    }
    assert!(
        min_gap >= 2.0 * RADIUS,
        "a touched the silent agent: gap {min_gap}"
    );
    // Heard again: no longer an obstacle.
    a.begin_tick(60, &x).unwrap();
    a.hear_state(1, &xb).unwrap();
    assert_eq!(a.silent().count(), 0);
}

#[test]
fn bad_messages_are_refused_without_changing_the_agent() {
    let mut a = agent(0, [3.0, 0.0], |_| {});
    a.begin_tick(5, &[0.0, 0.0, 0.0]).unwrap();
    let mut b = agent(1, [0.0, 0.0], |_| {});
    b.begin_tick(4, &[1.0, 0.0, 0.0]).unwrap();
    let stale = b.state_message::<N>(Encoding::Plain).unwrap();
    assert_eq!(a.receive(&stale), Err(InboxError::Stale { tick: 4 }));
    b.begin_tick(5, &[1.0, 0.0, 0.0]).unwrap();
    let mut own = b.state_message::<N>(Encoding::Plain).unwrap();
    own.header.sender = 0;
    assert_eq!(a.receive(&own), Err(InboxError::OwnId));
    let mut short = b.state_message::<N>(Encoding::Plain).unwrap();
    if let dss_core::msg::Body::State { state } = &mut short.body {
        *state = dss_core::msg::Values::plain(&[1.0, 0.0]).unwrap();
    }
    assert_eq!(
        a.receive(&short),
        Err(InboxError::WrongLength {
            expected: 3,
            got: 2
        })
    );
    assert_eq!(a.neighbours().count(), 0);
    let good = b.state_message::<N>(Encoding::Plain).unwrap();
    assert_eq!(a.receive(&good), Ok(()));
    a.select_neighbours();
    assert_eq!(a.neighbours().collect::<Vec<_>>(), vec![1]);
    // The sequence numbers count every message b built.
    assert_eq!(good.header.seq, 3);
}

#[test]
fn tick_driver_calls_out_of_order_are_errors_not_reruns() {
    let new = |id: u16| agent(id, [1.0, 0.0], |c| c.rounds = 2);
    let (mut a, mut b) = (new(0), new(1));
    let mut link = TestLink::new(Encoding::Plain);
    let mut d = TickDriver::<f32>::new();
    assert_eq!(d.step(&mut a, &mut link), Err(TickError::Idle));
    assert_eq!(
        d.begin(&mut a, &mut link, 0, &[f32::NAN, 0.0, 0.0]),
        Err(TickError::Begin(SolveError::NonFiniteInput))
    );
    assert_eq!(d.next_phase(), None);
    assert_eq!(d.begin(&mut a, &mut link, 0, &[0.0; 3]), Ok(Phase::Begin));
    assert_eq!(
        d.begin(&mut a, &mut link, 1, &[0.0; 3]),
        Err(TickError::InProgress {
            next: Phase::StateOut
        })
    );
    assert_eq!(
        d.step(&mut b, &mut link),
        Err(TickError::OtherAgent { id: 0, tick: 0 })
    );
    // The refused calls changed nothing: the tick runs its 4 + 2 x 7 + 1 phases once.
    let mut phases = vec![Phase::Begin];
    while *phases.last().unwrap() != Phase::Control {
        phases.push(d.step(&mut a, &mut link).expect("in order"));
    }
    assert_eq!(phases.len(), 19);
    assert_eq!(d.step(&mut a, &mut link), Err(TickError::Idle));
    assert_eq!(
        link.outbox.len(),
        3,
        "a state and a global per round, no copies alone"
    );
    assert_eq!(d.report().sent, 3);
    assert!(matches!(d.report().local, Some(Ok(_))));
    // A whole tick at once gives the control the agent holds.
    let u = d.run_tick(&mut a, &mut link, 1, &[0.0; 3]).expect("tick");
    assert_eq!(u, a.control());
    assert_eq!(d.next_phase(), None);
}
