//! Rebooting an agent in place: `Agent::unconfigured` (the all-zero agent a `static` holds) and
//! `Agent::reset`, against `Agent::new`, bit for bit; and the same for `Solver`.

mod common;

use common::{unicycle_cost, unicycle_ss};
use dss_core::msg::{Body, Header, Message, Values};
use dss_core::{
    Agent, AgentConfig, ConfigError, ControlBounds, Encoding, NoiseKey, Obstacle, SingleAgent,
    Solver, SsConfig, TrackingCost, Unicycle,
};

const H: usize = 20;
const M: usize = 64;
const B: usize = 3;
const N: usize = 64;
type TestAgent = Agent<f32, Unicycle, 3, 2, 1, B, H, M>;

/// Built at compile time: the unconfigured agent is a constant.
static IDLE: TestAgent = TestAgent::unconfigured(Unicycle);

fn cost(goal: [f32; 2]) -> TrackingCost<f32, 3, 2, 1> {
    let mut cost = unicycle_cost(goal);
    cost.agent_radius = 0.1;
    let _ = cost.add_obstacle(Obstacle::Circle {
        center: [1.0, 0.3],
        radius: 0.2,
    });
    cost
}

fn config(id: u16, horizon: usize) -> AgentConfig<f32, 2> {
    let mut config = AgentConfig::new(id, unicycle_ss(M, horizon, 2), 0.02);
    config.rounds = 2;
    config.seed = 5;
    config
}

/// Everything an agent sends and plans over `ticks` ticks next to a second agent, as bits.
fn run_pair(a: &mut TestAgent, b: &mut TestAgent, ticks: u32) -> Vec<u32> {
    let mut out = Vec::new();
    let mut x = [[0.0f32, 0.0, 0.0], [1.5, 0.2, 3.1]];
    let bits = |m: &Message<N>, out: &mut Vec<u32>| {
        let mut buf = [0u8; 1024];
        let n = dss_core::msg::encode(m, &mut buf).expect("fits");
        out.extend(buf[..n].iter().map(|&v| v as u32));
    };
    for tick in 0..ticks {
        let sa = {
            a.begin_tick(tick, &x[0]).unwrap();
            a.state_message::<N>(Encoding::Plain).unwrap()
        };
        b.begin_tick(tick, &x[1]).unwrap();
        let sb = b.state_message::<N>(Encoding::Plain).unwrap();
        bits(&sa, &mut out);
        a.receive(&sb).unwrap();
        b.receive(&sa).unwrap();
        a.select_neighbours();
        b.select_neighbours();
        for round in 0..a.config().rounds as u16 {
            a.local_update(round).unwrap();
            b.local_update(round).unwrap();
            let ca = a.copy_message::<N>(b.id(), Encoding::Plain).unwrap();
            let cb = b.copy_message::<N>(a.id(), Encoding::Plain).unwrap();
            if let Some(m) = &ca {
                bits(m, &mut out);
                b.receive(m).unwrap();
            }
            if let Some(m) = &cb {
                a.receive(m).unwrap();
            }
            a.global_update();
            b.global_update();
            let ga = a.global_message::<N>(Encoding::Plain).unwrap();
            let gb = b.global_message::<N>(Encoding::Plain).unwrap();
            bits(&ga, &mut out);
            a.receive(&gb).unwrap();
            b.receive(&ga).unwrap();
            let r = a.dual_update();
            out.extend([r.states.to_bits(), r.controls.to_bits()]);
            b.dual_update();
        }
        out.extend(a.plan().iter().flatten().map(|v| v.to_bits()));
        let (ua, ub) = (a.control(), b.control());
        x[0] = dss_core::Dynamics::step(&Unicycle, &x[0], &ua, 0.02);
        x[1] = dss_core::Dynamics::step(&Unicycle, &x[1], &ub, 0.02);
    }
    out
}

fn fresh(id: u16, goal: [f32; 2]) -> TestAgent {
    Agent::new(Unicycle, cost(goal), config(id, H)).unwrap()
}

#[test]
fn reset_after_use_is_bit_identical_to_new() {
    let reference = run_pair(&mut fresh(1, [3.0, 0.0]), &mut fresh(2, [-1.0, 0.0]), 6);

    // Used with another id, goal and horizon, then reset.
    let mut a = Agent::new(Unicycle, cost([0.0, 2.0]), config(7, 12)).unwrap();
    let mut b = fresh(2, [-1.0, 0.0]);
    let mut c = Agent::new(Unicycle, cost([1.0, 1.0]), config(8, 12)).unwrap();
    run_pair(&mut a, &mut c, 3);
    a.reset(cost([3.0, 0.0]), config(1, H)).unwrap();
    b.reset(cost([-1.0, 0.0]), config(2, H)).unwrap();
    assert_eq!(a.tick(), 0);
    assert_eq!(a.neighbours().count(), 0);
    assert_eq!(run_pair(&mut a, &mut b, 6), reference);

    // From the unconfigured constant (after it was poked at).
    let mut a = Box::new(IDLE.clone());
    let mut b = Box::new(IDLE.clone());
    poke(&mut a);
    a.reset(cost([3.0, 0.0]), config(1, H)).unwrap();
    b.reset(cost([-1.0, 0.0]), config(2, H)).unwrap();
    assert_eq!(run_pair(&mut a, &mut b, 6), reference);
}

#[test]
fn failed_reset_changes_nothing_and_errs_like_new() {
    let mut bad = config(1, H);
    bad.ss.horizon = H + 1;
    let new_err = Agent::<f32, Unicycle, 3, 2, 1, B, H, M>::new(Unicycle, cost([3.0, 0.0]), bad)
        .err()
        .unwrap();
    assert_eq!(
        new_err,
        ConfigError::ExceedsCapacity {
            field: "horizon",
            value: H + 1,
            capacity: H
        }
    );

    let reference = {
        let (mut a, mut b) = (fresh(1, [3.0, 0.0]), fresh(2, [-1.0, 0.0]));
        run_pair(&mut a, &mut b, 2);
        run_pair(&mut a, &mut b, 3)
    };
    let (mut a, mut b) = (fresh(1, [3.0, 0.0]), fresh(2, [-1.0, 0.0]));
    run_pair(&mut a, &mut b, 2);
    assert_eq!(a.reset(cost([3.0, 0.0]), bad), Err(new_err));
    let mut bad_rounds = config(1, H);
    bad_rounds.rounds = 0;
    assert_eq!(
        a.reset(cost([3.0, 0.0]), bad_rounds),
        Err(ConfigError::NotPositive { field: "rounds" })
    );
    let mut bad_cost = cost([3.0, 0.0]);
    bad_cost.q[0] = -1.0;
    assert_eq!(
        a.reset(bad_cost, config(1, H)),
        Err(ConfigError::Negative { field: "q" })
    );
    assert_eq!(run_pair(&mut a, &mut b, 3), reference);
}

/// Calls every method of an (unconfigured) agent with all kinds of input.
fn poke(a: &mut TestAgent) {
    let _ = a.begin_tick(0, &[0.1, 0.2, 0.3]);
    let _ = a.begin_tick(1, &[0.1, 0.2, 0.3]);
    let _ = a.state_message::<N>(Encoding::Plain);
    let _ = a.state_message::<N>(Encoding::Quantised);
    let header = Header::new(3, a.tick(), 0, 1);
    let empty = || Values::<N>::Plain(Default::default());
    let some = |n: usize| Values::<N>::plain(&[0.5f32; N][..n]).unwrap();
    for body in [
        Body::State { state: some(3) },
        Body::State { state: empty() },
        Body::Copy {
            subject: a.id(),
            x0: some(3),
            controls: empty(),
        },
        Body::Copy {
            subject: a.id(),
            x0: some(3),
            controls: some(2 * H),
        },
        Body::Global {
            states: empty(),
            controls: empty(),
        },
        Body::Global {
            states: some(3 * H),
            controls: some(2 * H),
        },
    ] {
        let _ = a.receive(&Message { header, body });
    }
    let _ = a.hear_state(3, &[0.0, 0.0, 0.0]);
    a.select_neighbours();
    let _ = a.local_update(0);
    let _ = a.copy_message::<N>(3, Encoding::Plain);
    let _ = a.hear_copy(3, &[0.0; 3], &[]);
    a.global_update();
    let _ = a.global_message::<N>(Encoding::Plain);
    let global = *a.global();
    let _ = a.hear_global(3, &global);
    a.dual_update();
    let _ = a.begin_tick(2, &[0.0; 3]);
    let _ = a.own_trajectory();
    let _ = a.next_seq();
}

#[test]
fn unconfigured_agent_is_idle_and_never_panics() {
    let mut a = Box::new(IDLE.clone());
    assert_eq!(a.id(), 0);
    assert!(a.plan().is_empty());
    assert_eq!(a.control(), [0.0, 0.0]);
    poke(&mut a);
    assert!(a.plan().is_empty());
    assert_eq!(a.control(), [0.0, 0.0]);
    assert_eq!(a.neighbours().count(), 0);
}

#[test]
fn solver_configure_is_new() {
    let mut cost = unicycle_cost::<f32, 0>([1.0, 0.0]);
    cost.agent_radius = 0.1;
    let problem = SingleAgent {
        dynamics: &Unicycle,
        cost: &cost,
        dt: 0.02,
        x0: [0.0; 3],
    };
    let config = SsConfig::new(M, H, 3, [0.8, 0.8]);
    let mut new = Solver::<f32, 2, 1, H, M>::new(config).unwrap();
    new.solve(&problem, NoiseKey::new(3)).unwrap();

    let mut solver = Solver::<f32, 2, 1, H, M>::unconfigured();
    assert!(solver.plan(0).is_empty());
    solver.shift();
    assert_eq!(
        solver.solve(&problem, NoiseKey::new(3)).unwrap().iterations,
        0
    );
    // Dirty it, then configure.
    solver
        .configure(SsConfig::new(M / 2, H / 2, 1, [0.3, 0.3]))
        .unwrap();
    solver.reset([0.7, -0.2]);
    solver.solve(&problem, NoiseKey::new(9)).unwrap();
    assert_eq!(
        solver.configure(SsConfig::new(0, H, 1, [0.8, 0.8])),
        Err(ConfigError::NotPositive { field: "samples" })
    );
    solver.configure(config).unwrap();
    solver.solve(&problem, NoiseKey::new(3)).unwrap();
    let bits = |s: &Solver<f32, 2, 1, H, M>| -> Vec<u32> {
        s.plan(0).iter().flatten().map(|v| v.to_bits()).collect()
    };
    assert_eq!(bits(&solver), bits(&new));
}

/// `select_neighbours` rearranges the neighbours in place: over a churning swarm (agents
/// crossing, states lost), a neighbour that stays keeps its copy plan and a new one starts at
/// rest, whatever the slots they move between.
#[test]
fn select_neighbours_keeps_each_copy_plan() {
    type Small = Agent<f32, Unicycle, 3, 2, 0, 4, 15, 32>;
    let n = 8;
    let angle = |i: usize| i as f32 * std::f32::consts::TAU / n as f32;
    let mut agents: Vec<Small> = (0..n)
        .map(|i| {
            let mut ss = SsConfig::new(32, 15, 2, [0.8, 0.8]);
            ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
            let mut c = AgentConfig::new(i as u16 + 1, ss, 0.05);
            c.rounds = 2;
            c.neighbour_radius = 1.6;
            c.max_neighbours = 3;
            c.seed = 3;
            let a = angle(i);
            let goal = [-1.5 * a.cos(), -1.5 * a.sin(), 0.0];
            let mut cost = TrackingCost::new([0.8, 0.8, 0.0], [10.0, 10.0, 0.0], [0.1, 0.05], goal);
            cost.agent_radius = 0.1;
            Agent::new(Unicycle, cost, c).unwrap()
        })
        .collect();
    let mut x: Vec<[f32; 3]> = (0..n)
        .map(|i| [1.5 * angle(i).cos(), 1.5 * angle(i).sin(), angle(i) + 3.0])
        .collect();
    let lost = |t: u32, i: usize, j: usize| (t as usize * 7 + i * 3 + j * 5).is_multiple_of(4);
    let (mut stayed, mut moved, mut joined, mut left) = (0, 0, 0, 0);
    for t in 0..80u32 {
        let mut states: Vec<Message<N>> = Vec::new();
        for (i, a) in agents.iter_mut().enumerate() {
            a.begin_tick(t, &x[i]).unwrap();
            states.push(a.state_message(Encoding::Plain).unwrap());
        }
        for i in 0..n {
            for j in 0..n {
                if i != j && !lost(t, i, j) {
                    agents[j].receive(&states[i]).unwrap();
                }
            }
        }
        for a in agents.iter_mut() {
            let before: Vec<(u16, Vec<[f32; 2]>)> = a
                .neighbours()
                .collect::<Vec<_>>()
                .into_iter()
                .map(|id| (id, a.copy(id).unwrap().1.to_vec()))
                .collect();
            a.select_neighbours();
            let after: Vec<u16> = a.neighbours().collect();
            assert!(after.windows(2).all(|w| w[0] < w[1]), "ordered by id");
            for (k, id) in after.iter().enumerate() {
                let plan = a.copy(*id).unwrap().1;
                match before.iter().position(|(b, _)| b == id) {
                    Some(p) => {
                        assert_eq!(plan, &before[p].1[..], "agent {} copy {id}", a.id());
                        stayed += 1;
                        moved += (p != k) as u32;
                    }
                    None => {
                        assert!(plan.iter().all(|u| *u == [0.0, 0.0]));
                        joined += 1;
                    }
                }
            }
            left += before.iter().filter(|(id, _)| !after.contains(id)).count();
        }
        for round in 0..2u16 {
            let mut copies = Vec::new();
            for a in agents.iter_mut() {
                a.local_update(round).unwrap();
                for j in a.neighbours().collect::<Vec<_>>() {
                    copies.extend(a.copy_message::<N>(j, Encoding::Plain).unwrap());
                }
            }
            for m in &copies {
                for a in agents.iter_mut() {
                    let _ = a.receive(m);
                }
            }
            let mut globals = Vec::new();
            for a in agents.iter_mut() {
                a.global_update();
                globals.push(a.global_message::<N>(Encoding::Plain).unwrap());
            }
            for (i, m) in globals.iter().enumerate() {
                for (j, a) in agents.iter_mut().enumerate() {
                    if i != j && !lost(t + 1, i, j) {
                        let _ = a.receive(m);
                    }
                }
            }
            for a in agents.iter_mut() {
                a.dual_update();
            }
        }
        for (i, a) in agents.iter().enumerate() {
            x[i] = dss_core::Dynamics::step(&Unicycle, &x[i], &a.control(), 0.05);
        }
    }
    // The swarm churned: neighbours stayed (some in another slot), joined and left.
    assert!(
        stayed > 100 && moved > 10 && joined > 20 && left > 20,
        "stayed {stayed} moved {moved} joined {joined} left {left}"
    );
}
