//! ADMM consensus on small unicycle swarms with perfect message delivery.

use dss_core::cost::segment_enters_ball;
use dss_core::{
    Agent, AgentConfig, ControlBounds, Dynamics, Mpc, NoiseKey, Shape, SsConfig, TrackingCost,
    Trajectory, Unicycle,
};

const H: usize = 30;
const M: usize = 256;
/// One own block plus at most three neighbours.
const B: usize = 4;
const DT: f32 = 0.02;
const RADIUS: f32 = 0.1;
const TICKS: u32 = 400;
/// ADMM rounds per tick (the paper uses 50; 10 suffice for two to four agents).
const ROUNDS: usize = 10;
const TOLERANCE: f32 = 0.15;

type UnicycleAgent = Agent<f32, Unicycle, 3, 2, 0, B, H, M>;

fn ss_config() -> SsConfig<f32, 2> {
    let mut ss = SsConfig::new(M, H, 2, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
    ss
}

fn cost(goal: [f32; 2]) -> TrackingCost<f32, 3, 2, 0> {
    let mut cost = TrackingCost::new(
        [0.8, 0.8, 0.0],
        [10.0, 10.0, 0.0],
        [0.1, 0.05],
        [goal[0], goal[1], 0.0],
    );
    cost.agent_radius = RADIUS;
    cost
}

struct Outcome {
    collisions: u32,
    final_errors: Vec<f32>,
    /// State part of the primal residual (summed over agents), every round of the first tick
    /// after agents became neighbours.
    residuals: Vec<f32>,
}

/// Counts inter-agent collisions on the executed motion from `before` to `after`, continuously.
fn pair_collisions(before: &[[f32; 3]], after: &[[f32; 3]]) -> u32 {
    let mut hits = 0;
    for a in 0..before.len() {
        for b in a + 1..before.len() {
            let rel0 = [before[a][0] - before[b][0], before[a][1] - before[b][1]];
            let rel1 = [after[a][0] - after[b][0], after[a][1] - after[b][1]];
            hits += segment_enters_ball(&rel0, &rel1, &[0.0, 0.0], 2.0 * RADIUS) as u32;
        }
    }
    hits
}

fn run_dss(starts: &[[f32; 3]], goals: &[[f32; 2]], rounds: usize, seed: u64) -> Outcome {
    let mut agents: Vec<UnicycleAgent> = starts
        .iter()
        .zip(goals)
        .enumerate()
        .map(|(i, (_, goal))| {
            let mut config = AgentConfig::new(i as u16, ss_config(), DT);
            config.rounds = rounds;
            config.agent_radius = RADIUS;
            Agent::new(Unicycle, cost(*goal), config).expect("valid agent")
        })
        .collect();
    let mut x: Vec<[f32; 3]> = starts.to_vec();
    let mut collisions = 0;
    let mut residuals = Vec::new();
    for tick in 0..TICKS {
        let states: Vec<[f32; 3]> = agents
            .iter_mut()
            .zip(&x)
            .map(|(a, s)| a.begin_tick(tick, s).expect("finite"))
            .collect();
        for a in agents.iter_mut() {
            for (j, s) in states.iter().enumerate() {
                if j as u16 != a.id() {
                    a.hear_state(j as u16, s).expect("valid state");
                }
            }
            a.select_neighbours();
        }
        let mut tick_residuals = Vec::new();
        for round in 0..rounds as u16 {
            for a in agents.iter_mut() {
                a.local_update(round, seed).expect("finite");
            }
            let mut copies = Vec::new();
            for a in agents.iter() {
                for j in a.neighbours().collect::<Vec<_>>() {
                    let (x0, u) = a.copy(j).expect("neighbour");
                    copies.push((a.id(), j, x0, u.to_vec()));
                }
            }
            for (sender, subject, x0, u) in copies {
                agents[subject as usize]
                    .hear_copy(sender, &x0, &u)
                    .expect("valid copy");
            }
            let globals: Vec<Trajectory<f32, 3, 2, H>> =
                agents.iter_mut().map(|a| *a.global_update().0).collect();
            for a in agents.iter_mut() {
                for (j, g) in globals.iter().enumerate() {
                    if j as u16 != a.id() {
                        a.hear_global(j as u16, g).expect("valid global");
                    }
                }
            }
            let residual: f32 = agents.iter_mut().map(|a| a.dual_update().states).sum();
            tick_residuals.push(residual);
        }
        if residuals.is_empty() && agents.iter().any(|a| a.neighbours().count() > 0) && tick > 0 {
            residuals = tick_residuals.clone();
        }
        let next: Vec<[f32; 3]> = agents
            .iter()
            .zip(&x)
            .map(|(a, s)| Unicycle.step(s, &a.control(), DT))
            .collect();
        collisions += pair_collisions(&x, &next);
        x = next;
    }
    let final_errors = x
        .iter()
        .zip(goals)
        .map(|(p, g)| ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt())
        .collect();
    Outcome {
        collisions,
        final_errors,
        residuals,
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
        collisions += pair_collisions(&x, &next);
        x = next;
    }
    let final_errors = x
        .iter()
        .zip(goals)
        .map(|(p, g)| ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt())
        .collect();
    Outcome {
        collisions,
        final_errors,
        residuals: Vec::new(),
    }
}

fn head_on() -> (Vec<[f32; 3]>, Vec<[f32; 2]>) {
    (
        vec![[0.0, 0.0, 0.0], [3.0, 0.0, core::f32::consts::PI]],
        vec![[3.0, 0.0], [0.0, 0.0]],
    )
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
    let alone = run_alone(&starts, &goals, 1);
    assert!(
        alone.collisions > 0,
        "planning alone, the two must meet head-on"
    );
    let dss = run_dss(&starts, &goals, ROUNDS, 1);
    assert_eq!(dss.collisions, 0, "with consensus: no collision");
    for e in &dss.final_errors {
        assert!(*e < TOLERANCE, "final errors {:?}", dss.final_errors);
    }
}

#[test]
fn four_agent_crossing_consensus_avoids_what_planning_alone_hits() {
    let (starts, goals) = crossing();
    let alone = run_alone(&starts, &goals, 2);
    assert!(
        alone.collisions > 0,
        "planning alone, they meet in the middle"
    );
    let dss = run_dss(&starts, &goals, ROUNDS, 2);
    assert_eq!(dss.collisions, 0, "with consensus: no collision");
    for e in &dss.final_errors {
        assert!(*e < TOLERANCE, "final errors {:?}", dss.final_errors);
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
