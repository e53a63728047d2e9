//! Run metrics, as in the paper's Table I, and the run's outputs.
//!
//! - **Task completion rate**: the share of agents whose position is within `goal_tolerance` of
//!   its goal at the end of the run.
//! - **Inter-agent collisions**: events. Two agents are in contact during a step when the
//!   segments they sweep come closer than twice the agent radius at any instant of the step
//!   (relative motion is linear over a step, so the closest approach is exact); an event is
//!   counted when a pair comes into contact after a step without contact. Agents that pass
//!   through each other between two instants are caught.
//! - **Obstacle collisions**: the same for an agent (radius included) against each obstacle.
//! - **Trajectory cost**: the paper's quadratic cost over the executed trajectory, summed over
//!   agents: `sum_t (x_t - x_ref)' Q (x_t - x_ref) + u_t' R u_t` (with `u_ref`) plus the terminal
//!   `Qf` term of the final state.
//! - **Computation time**: wall time of the whole run.

use crate::radio::RadioCounters;
use crate::scenario::RunOptions;
use crate::scenario::{goal_position, Fault, Scenario};
use dss_core::cost::agents_meet;
use dss_core::Obstacle;
use serde::Serialize;

/// One agent at the end of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AgentOutcome {
    /// Distance from the goal at the end (m).
    pub final_error: f64,
    /// Within the goal tolerance at the end.
    pub arrived: bool,
}

/// What `results.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunResult {
    /// Scenario name.
    pub scenario: String,
    /// Robot model.
    pub system: String,
    /// distributed or centralized.
    pub mode: String,
    /// Shape function.
    pub optimizer: String,
    /// Seed.
    pub seed: u64,
    /// Agents.
    pub agents: usize,
    /// Ticks run.
    pub ticks: u32,
    /// Share of agents at their goal at the end, in percent.
    pub completion_percent: f64,
    /// Inter-agent collision events.
    pub inter_agent_collisions: u32,
    /// Obstacle collision events.
    pub obstacle_collisions: u32,
    /// Executed trajectory cost, summed over agents.
    pub trajectory_cost: f64,
    /// Wall time of the run (s). Not deterministic.
    pub wall_time_s: f64,
    /// Worker threads. Not part of the outcome.
    pub threads: usize,
    /// Radio counters.
    pub radio: RadioCounters,
    /// Received messages refused by decoding, by the replay guard or by an agent's inbox
    /// (the total of `inbox`'s `rejected_*` and `guard_full`).
    pub rejected_messages: u64,
    /// What became of the messages received, per reception (thread swarm; the firmware swarm
    /// reports only the total, `rejected_messages`).
    pub inbox: Option<InboxCounters>,
    /// Per agent.
    pub per_agent: Vec<AgentOutcome>,
    /// Agent faults injected (from the scenario).
    pub faults: Vec<Fault>,
    /// Executed positions `[x, y, z]`, per tick (the start first), per agent.
    #[serde(skip)]
    pub trajectories: Vec<Vec<[f64; 3]>>,
}

/// Per reception (one complete message, one receiver): what became of it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct InboxCounters {
    /// Taken by the receiving agent.
    pub accepted: u64,
    /// A copy meant for another agent (every agent hears every copy in range).
    pub not_for_me: u64,
    /// From another tick (late with latency, or replayed from an earlier tick): ignored, not
    /// counted as rejected.
    pub stale: u64,
    /// Refused for its MAC (a foreign transmitter: another key, or no MAC).
    pub rejected_auth: u64,
    /// Refused by the replay guard: older than what it admitted from that sender.
    pub rejected_replay: u64,
    /// Refused by the replay guard: the same tick and seq as a frame already admitted (a
    /// duplicate message, or a replay of one from this tick).
    pub rejected_duplicate: u64,
    /// Refused because the replay guard's table was full of senders of this tick.
    pub guard_full: u64,
    /// Refused for the frame's CRC-32 after reassembly. Over the radio this stays 0: every
    /// corrupted fragment is refused for its own CRC-16 before reassembly, so nothing corrupted
    /// is ever delivered.
    pub rejected_crc: u64,
    /// Refused on decoding otherwise (version, parse, numbers; also a frame with a MAC tag at
    /// a receiver that expects none).
    pub rejected_malformed: u64,
    /// Refused by the agent's inbox (its own id, e.g. a replay of its own message; wrong
    /// length; non-finite).
    pub rejected_inbox: u64,
}

impl InboxCounters {
    /// Every refusal: what `rejected_messages` counts.
    pub fn rejected(&self) -> u64 {
        self.rejected_auth
            + self.rejected_replay
            + self.rejected_duplicate
            + self.guard_full
            + self.rejected_crc
            + self.rejected_malformed
            + self.rejected_inbox
    }

    /// Adds `other` to these counts.
    pub fn add(&mut self, other: &InboxCounters) {
        self.accepted += other.accepted;
        self.not_for_me += other.not_for_me;
        self.stale += other.stale;
        self.rejected_auth += other.rejected_auth;
        self.rejected_replay += other.rejected_replay;
        self.rejected_duplicate += other.rejected_duplicate;
        self.guard_full += other.guard_full;
        self.rejected_crc += other.rejected_crc;
        self.rejected_malformed += other.rejected_malformed;
        self.rejected_inbox += other.rejected_inbox;
    }
}

/// Accumulates metrics while a run goes.
pub struct Metrics {
    trajectories: Vec<Vec<[f64; 3]>>,
    pair_contact: Vec<bool>,
    obstacle_contact: Vec<bool>,
    inter_agent: u32,
    obstacle: u32,
    cost: f64,
    obstacles: Vec<Obstacle<f64>>,
}

impl Metrics {
    /// Starts from the agents' start positions.
    pub fn new(scenario: &Scenario, start: &[[f64; 3]]) -> Self {
        let n = start.len();
        let obstacles = scenario
            .obstacles
            .iter()
            .map(|o| match o.z {
                None => Obstacle::Circle {
                    center: o.center,
                    radius: o.radius,
                },
                Some([z_min, z_max]) => Obstacle::Cylinder {
                    center: o.center,
                    radius: o.radius,
                    z_min,
                    z_max,
                },
            })
            .collect::<Vec<_>>();
        Self {
            trajectories: start.iter().map(|p| vec![*p]).collect(),
            pair_contact: vec![false; n * n],
            obstacle_contact: vec![false; n * obstacles.len()],
            inter_agent: 0,
            obstacle: 0,
            cost: 0.0,
            obstacles,
        }
    }

    /// Records one step of every agent: positions before and after, and each agent's stage cost.
    pub fn record(
        &mut self,
        scenario: &Scenario,
        before: &[[f64; 3]],
        after: &[[f64; 3]],
        stage_cost: &[f64],
    ) {
        let n = before.len();
        let reach = 2.0 * scenario.agent_radius;
        for a in 0..n {
            for b in a + 1..n {
                let contact = agents_meet(&before[a], &after[a], &before[b], &after[b], reach);
                let was = &mut self.pair_contact[a * n + b];
                if contact && !*was {
                    self.inter_agent += 1;
                }
                *was = contact;
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let contact = o.swept_hit(&before[a], &after[a], scenario.agent_radius);
                let was = &mut self.obstacle_contact[a * self.obstacles.len() + k];
                if contact && !*was {
                    self.obstacle += 1;
                }
                *was = contact;
            }
            self.trajectories[a].push(after[a]);
        }
        self.cost += stage_cost.iter().sum::<f64>();
    }

    /// The result of the run.
    pub fn finish(
        mut self,
        scenario: &Scenario,
        options: &RunOptions,
        wall_time_s: f64,
        radio: RadioCounters,
        rejected_messages: u64,
        terminal_cost: f64,
    ) -> RunResult {
        let mut per_agent = Vec::new();
        for (traj, spec) in self.trajectories.iter().zip(&scenario.agents) {
            let end = traj.last().copied().unwrap_or_default();
            let goal = goal_position(scenario, &spec.goal);
            let error = ((end[0] - goal[0]).powi(2)
                + (end[1] - goal[1]).powi(2)
                + (end[2] - goal[2]).powi(2))
            .sqrt();
            per_agent.push(AgentOutcome {
                final_error: error,
                arrived: error < scenario.goal_tolerance,
            });
        }
        self.cost += terminal_cost;
        let arrived = per_agent.iter().filter(|a| a.arrived).count();
        RunResult {
            scenario: scenario.name.clone(),
            system: format!("{:?}", scenario.system).to_lowercase(),
            mode: options.mode.name().to_string(),
            optimizer: options.optimizer.name().to_string(),
            seed: options.seed,
            agents: per_agent.len(),
            ticks: scenario.ticks,
            completion_percent: 100.0 * arrived as f64 / per_agent.len().max(1) as f64,
            inter_agent_collisions: self.inter_agent,
            obstacle_collisions: self.obstacle,
            trajectory_cost: self.cost,
            wall_time_s,
            threads: options.threads,
            radio,
            rejected_messages,
            inbox: None,
            per_agent,
            faults: scenario.faults.clone(),
            trajectories: self.trajectories,
        }
    }
}
