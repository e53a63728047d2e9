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
//!
//! Per agent, what happened to it (`per_agent` of `results.json`): its arrival tick (the first
//! tick from which it stays within the goal tolerance to the end), its least clearance to any
//! other agent and to any obstacle over the run (surface to surface, over every step's motion:
//! [`crate::clearance`]), the collision events it took part in, and what its solver did (the
//! SS status summed over its local updates, the copies its core dropped for a full table).

use crate::clearance;
use crate::config::RadioConfig;
use crate::radio::RadioCounters;
use crate::scenario::RunOptions;
use crate::scenario::{goal_position, Fault, InteractionSpec, ObstacleSpec, Scenario};
use crate::series::{AgentTick, Series};
use dss_core::cost::agents_meet;
use dss_core::msg::DecodeError;
use dss_core::{InboxError, Obstacle, SolveError, SsStatus};
use serde::Serialize;
use std::time::Instant;

/// The layout version of `results.json`: 2 adds `schema_version`, `program_version`,
/// `settings`, `ss` and the per-agent arrival, clearance, collision and solver fields to the
/// keys of version 1; 3 adds `git_commit`, `resolved_scenario`, `units` and the per-agent
/// `id`. The keys of earlier versions are unchanged.
pub const SCHEMA_VERSION: u32 = 3;

/// One agent at the end of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AgentOutcome {
    /// Its index in the scenario's `[[agents]]` (its agent id on the radio).
    pub id: usize,
    /// Distance from the goal at the end (m).
    pub final_error: f64,
    /// Within the goal tolerance at the end.
    pub arrived: bool,
    /// Ticks run when it was within the goal tolerance for good (from then to the end; 0: it
    /// started there); `None` if it is not there at the end.
    pub arrival_tick: Option<u32>,
    /// Least clearance to any other agent over the run (m, surface to surface; negative:
    /// overlap); `None` when it is alone.
    pub min_separation_agents_m: Option<f64>,
    /// Least clearance to any obstacle over the run (m, agent surface to the obstacle's solid);
    /// `None` without obstacles.
    pub min_separation_obstacles_m: Option<f64>,
    /// The inter-agent collision events it took part in.
    pub collisions_with_agents: Vec<AgentContact>,
    /// Its obstacle collision events.
    pub collisions_with_obstacles: Vec<ObstacleContact>,
    /// Its local updates, summed over the run (distributed thread swarm; `None` for the
    /// centralised mode, whose one search is the run's `ss`, and for the firmware swarm).
    pub ss: Option<SsCounters>,
    /// Copies of it that its core dropped because its table of holders was full, over the run
    /// and every reboot (distributed thread swarm only).
    pub dropped_copies: Option<u32>,
    /// How the others heard it (distributed thread swarm only).
    pub heard: Option<HeardBy>,
    /// Its IPOPT local updates, summed over the run (distributed IPOPT, feature `ipopt`); its
    /// `ticks_not_solved` counts its own ticks with a solve that did not converge.
    #[cfg(feature = "ipopt")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ipopt: Option<crate::ipopt::IpoptCounters>,
}

/// How the other agents heard one agent over a run (distributed thread swarm).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct HeardBy {
    /// Its messages that another agent's inbox accepted.
    pub accepted_by_others: u64,
    /// The last tick in which another agent accepted a message of it; `None`: never.
    pub last_accepted_tick: Option<u32>,
    /// Its messages that another agent's replay guard refused for want of room
    /// (`InboxError::GuardFull`: the guard full of nearer senders of the tick).
    pub guard_full_by_others: u64,
    /// The ticks at which it rejoined the swarm after a reboot: the first tick it ran once its
    /// clock had adopted the swarm's tick (`dss_core::TickSync`).
    pub rejoined_at: Vec<u32>,
}

/// An inter-agent collision event: contact began in the step from `tick` to `tick + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct AgentContact {
    /// Control tick of the step.
    pub tick: u32,
    /// The other agent.
    pub agent: usize,
}

/// An obstacle collision event: contact began in the step from `tick` to `tick + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ObstacleContact {
    /// Control tick of the step.
    pub tick: u32,
    /// The obstacle (its index in the scenario).
    pub obstacle: usize,
}

/// What stochastic search did over a run: `dss_core::SsStatus` of every solve, summed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SsCounters {
    /// Solves (local updates, or the centralised search's ticks).
    pub solves: u64,
    /// Solves that did not run (a `dss_core::SolveError`; the plan stayed as it was).
    pub failed_solves: u64,
    /// SS iterations run.
    pub iterations: u64,
    /// Iterations that found no valid sample and left the plan unchanged.
    pub skipped_iterations: u64,
    /// Samples excluded for a non-finite cost.
    pub rejected_samples: u64,
    /// Solves whose best sample of the last iteration still collided.
    pub best_in_collision: u64,
}

impl SsCounters {
    /// Counts one solve.
    pub fn add<S>(&mut self, solve: &Result<SsStatus<S>, SolveError>) {
        self.solves += 1;
        match solve {
            Ok(s) => {
                self.iterations += s.iterations as u64;
                self.skipped_iterations += s.skipped_iterations as u64;
                self.rejected_samples += s.rejected_samples as u64;
                self.best_in_collision += (s.best_collisions > 0) as u64;
            }
            Err(_) => self.failed_solves += 1,
        }
    }

    /// Adds `other` to these counts.
    pub fn merge(&mut self, other: &SsCounters) {
        add_fields!(self, other; solves, failed_solves, iterations, skipped_iterations,
            rejected_samples, best_in_collision);
    }
}

/// The settings a run ran with: the scenario after the preset, with the optimizer's own
/// values of the per-optimizer settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSettings {
    /// `paper` (the method as published, `--paper`) or `method` (the scenario as written).
    pub preset: &'static str,
    /// The scenario sets method keys (`plan_dt`, `[interaction]`, `approach_radius`, `avoid_globals`,
    /// `escape_contacts`, `search.mppi_ess`); without them the two presets are the same run.
    pub method_keys: bool,
    /// distributed or centralized.
    pub mode: String,
    /// Shape function.
    pub optimizer: String,
    /// Seed.
    pub seed: u64,
    /// Control period (s).
    pub dt: f64,
    /// Planning step (s).
    pub plan_dt: f64,
    /// Horizon (planning steps).
    pub horizon: usize,
    /// Samples per SS iteration.
    pub samples: usize,
    /// SS iterations per ADMM round.
    pub ss_iterations: usize,
    /// ADMM rounds per tick.
    pub admm_rounds: usize,
    /// State penalty.
    pub rho: f64,
    /// Control penalty.
    pub mu: f64,
    /// Centralised SS iterations per tick.
    pub centralized_iterations: usize,
    /// MPPI temperature.
    pub mppi_eta: f64,
    /// MPPI's temperature by effective sample size, a fraction of the samples (absent: the
    /// fixed `mppi_eta`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mppi_ess: Option<f64>,
    /// Elite fraction.
    pub elite: f64,
    /// Tsallis q.
    pub tsallis_q: f64,
    /// Sampling std.
    pub sigma: Vec<f64>,
    /// Agent radius (m).
    pub agent_radius: f64,
    /// Planner clearance (m).
    pub safety_margin: f64,
    /// Goal tolerance (m).
    pub goal_tolerance: f64,
    /// Neighbourhood radius (m).
    pub neighbour_radius: f64,
    /// Most neighbours.
    pub max_neighbours: usize,
    /// Soft interaction terms.
    pub interaction: InteractionSpec,
    /// Neighbours by predicted closest approach under this many metres (absent: the nearest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub approach_radius: Option<f64>,
    /// Plans kept clear of the neighbours' announced globals.
    pub avoid_globals: bool,
    /// Contacts counted only while closing in.
    pub escape_contacts: bool,
    /// Quantised messages.
    pub quantised: bool,
    /// Radio model (the key is not written).
    pub radio: RadioConfig,
    /// Obstacles.
    pub obstacles: usize,
}

impl RunSettings {
    /// The settings of `scenario` run with `options`.
    pub fn of(scenario: &Scenario, options: &RunOptions) -> Self {
        let o = options.optimizer;
        Self {
            preset: if scenario.paper { "paper" } else { "method" },
            method_keys: scenario.has_method_keys(),
            mode: options.mode.name().to_string(),
            optimizer: o.name().to_string(),
            seed: options.seed,
            dt: scenario.dt,
            plan_dt: scenario.plan_dt(),
            horizon: scenario.horizon,
            samples: scenario.samples,
            ss_iterations: scenario.ss_iterations,
            admm_rounds: scenario.admm_rounds.get(o),
            rho: scenario.rho.get(o),
            mu: scenario.mu.get(o),
            centralized_iterations: scenario.centralized_iterations.get(o),
            mppi_eta: scenario.mppi_eta,
            mppi_ess: scenario.mppi_ess,
            elite: scenario.elite,
            tsallis_q: scenario.tsallis_q,
            sigma: scenario.sigma.clone(),
            agent_radius: scenario.agent_radius,
            safety_margin: scenario.safety_margin,
            goal_tolerance: scenario.goal_tolerance,
            neighbour_radius: scenario.neighbour_radius,
            max_neighbours: scenario.max_neighbours,
            interaction: scenario.interaction,
            approach_radius: scenario.approach_radius,
            avoid_globals: scenario.avoid_globals,
            escape_contacts: scenario.escape_contacts,
            quantised: scenario.quantised,
            radio: scenario.radio,
            obstacles: scenario.obstacles.len(),
        }
    }
}

/// What `results.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunResult {
    /// Layout version of this file ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The dss-host version that ran it.
    pub program_version: String,
    /// The git commit the program was built from (`unknown` when built outside a checkout).
    pub git_commit: String,
    /// The settings it ran with.
    pub settings: RunSettings,
    /// The scenario as it ran: the file's keys after the command line's overrides (`--set`,
    /// `--ticks`, ...), in the file's layout (TOML as JSON). With `settings.preset` `paper`,
    /// the method keys it lists were ignored.
    pub resolved_scenario: serde_json::Value,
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
    /// Stochastic search over the run: every agent's local updates summed (distributed), or
    /// the one joint search (centralised); `None` for the firmware swarm.
    pub ss: Option<SsCounters>,
    /// The IPOPT solves of an IPOPT baseline run (feature `ipopt`, docs/ipopt.md); absent
    /// otherwise.
    #[cfg(feature = "ipopt")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ipopt: Option<crate::ipopt::IpoptCounters>,
    /// The unit of every quantity of this file, by dotted key (`per_agent[].final_error`):
    /// [`crate::units::RESULT_UNITS`].
    pub units: std::collections::BTreeMap<&'static str, &'static str>,
    /// Executed positions `[x, y, z]`, per tick (the start first), per agent.
    #[serde(skip)]
    pub trajectories: Vec<Vec<[f64; 3]>>,
    /// The run over time (the summary figure's data, the planned trajectories).
    #[serde(skip)]
    pub series: Series,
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
    /// Refused for the frame's CRC-32 after reassembly: 0 over the radio for the errors the
    /// fragments' CRC-16 always detects; a multi-bit error or a burst the CRC-16 missed ends
    /// here, never delivered.
    pub rejected_crc: u64,
    /// Refused on decoding otherwise (version, parse, numbers; also a frame with a MAC tag at
    /// a receiver that expects none).
    pub rejected_malformed: u64,
    /// Refused by the agent's inbox (its own id, e.g. a replay of its own message; wrong
    /// length; non-finite).
    pub rejected_inbox: u64,
    /// Read by a rebooted agent for its tick only, while its clock was not yet synced (it
    /// runs no tick then: `dss_core::TickSync`).
    pub listened: u64,
    /// Delivered to an agent that was down (crashed, or rebooting): heard by nobody.
    pub while_down: u64,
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

    /// Counts what an agent's inbox (or its replay guard) did with a message that decoded.
    pub fn taken(&mut self, taken: Result<(), InboxError>) {
        match taken {
            Ok(()) => self.accepted += 1,
            Err(InboxError::NotForMe { .. }) => self.not_for_me += 1,
            // A late message from an earlier tick is normal with latency.
            Err(InboxError::Stale { .. }) => self.stale += 1,
            Err(InboxError::Replayed { .. }) => self.rejected_replay += 1,
            Err(InboxError::Duplicate { .. }) => self.rejected_duplicate += 1,
            Err(InboxError::GuardFull { .. }) => self.guard_full += 1,
            Err(_) => self.rejected_inbox += 1,
        }
    }

    /// Counts a frame refused on its checks or its decoding.
    pub fn refused(&mut self, e: DecodeError) {
        match e {
            DecodeError::BadMac => self.rejected_auth += 1,
            DecodeError::BadCrc => self.rejected_crc += 1,
            _ => self.rejected_malformed += 1,
        }
    }

    /// Adds `other` to these counts.
    pub fn add(&mut self, other: &InboxCounters) {
        add_fields!(self, other; accepted, not_for_me, stale, rejected_auth, rejected_replay,
            rejected_duplicate, guard_full, rejected_crc, rejected_malformed, rejected_inbox,
            listened, while_down);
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
    /// Steps recorded (the tick of the next one).
    steps: u32,
    /// Per agent: least clearance to another agent, to an obstacle, so far.
    min_agents: Vec<f64>,
    min_obstacles: Vec<f64>,
    /// Per agent: its collision events.
    agent_events: Vec<Vec<AgentContact>>,
    obstacle_events: Vec<Vec<ObstacleContact>>,
    /// The run over time, and when the last step was recorded.
    series: Series,
    last_step: Instant,
}

impl Metrics {
    /// Starts from the agents' start positions.
    pub fn new(scenario: &Scenario, start: &[[f64; 3]]) -> Self {
        let n = start.len();
        let obstacles = scenario
            .obstacles
            .iter()
            .map(ObstacleSpec::obstacle)
            .collect::<Vec<_>>();
        Self {
            trajectories: start.iter().map(|p| vec![*p]).collect(),
            pair_contact: vec![false; n * n],
            obstacle_contact: vec![false; n * obstacles.len()],
            inter_agent: 0,
            obstacle: 0,
            cost: 0.0,
            obstacles,
            steps: 0,
            min_agents: vec![f64::INFINITY; n],
            min_obstacles: vec![f64::INFINITY; n],
            agent_events: vec![Vec::new(); n],
            obstacle_events: vec![Vec::new(); n],
            series: Series::default(),
            last_step: Instant::now(),
        }
    }

    /// The run over time so far, to add the swarm's own records (residuals, plans) to.
    pub fn series_mut(&mut self) -> &mut Series {
        &mut self.series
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
        let (radius, tick) = (scenario.agent_radius, self.steps);
        let mut closest = f64::INFINITY;
        for a in 0..n {
            for b in a + 1..n {
                let contact =
                    agents_meet(&before[a], &after[a], &before[b], &after[b], 2.0 * radius);
                let was = &mut self.pair_contact[a * n + b];
                if contact && !*was {
                    self.inter_agent += 1;
                    self.agent_events[a].push(AgentContact { tick, agent: b });
                    self.agent_events[b].push(AgentContact { tick, agent: a });
                }
                *was = contact;
                let gap = clearance::agents(&before[a], &after[a], &before[b], &after[b], radius);
                self.min_agents[a] = self.min_agents[a].min(gap);
                self.min_agents[b] = self.min_agents[b].min(gap);
                closest = closest.min(gap);
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let contact = o.swept_hit(&before[a], &after[a], radius);
                let was = &mut self.obstacle_contact[a * self.obstacles.len() + k];
                if contact && !*was {
                    self.obstacle += 1;
                    self.obstacle_events[a].push(ObstacleContact { tick, obstacle: k });
                }
                *was = contact;
                let gap = clearance::obstacle(o, &before[a], &after[a], radius);
                self.min_obstacles[a] = self.min_obstacles[a].min(gap);
            }
            self.trajectories[a].push(after[a]);
        }
        self.cost += stage_cost.iter().sum::<f64>();
        self.steps += 1;
        self.record_series(scenario, after, stage_cost, closest);
    }

    /// Records every agent over the step just recorded ([`Metrics::record`]): `rows` hold
    /// its state, control, stage cost and solver status; its distances to its goal and to the
    /// nearest other agent are filled in here, from the positions after the step.
    pub fn record_agents(&mut self, scenario: &Scenario, mut rows: Vec<AgentTick>) {
        let now: Vec<[f64; 3]> = self
            .trajectories
            .iter()
            .map(|t| t.last().copied().unwrap_or_default())
            .collect();
        for (a, (row, spec)) in rows.iter_mut().zip(&scenario.agents).enumerate() {
            row.goal_distance_m = distance(&now[a], &goal_position(scenario, &spec.goal));
            row.nearest_m = now
                .iter()
                .enumerate()
                .filter(|&(b, _)| b != a)
                .map(|(_, p)| distance(&now[a], p))
                .reduce(f64::min);
        }
        self.series.agents.push(rows);
    }

    /// The step in the series: closest approach (centre to centre), agents at their goal, stage
    /// cost and the tick's wall time.
    fn record_series(
        &mut self,
        scenario: &Scenario,
        after: &[[f64; 3]],
        stage_cost: &[f64],
        closest_gap: f64,
    ) {
        let now = Instant::now();
        let s = &mut self.series;
        s.tick_wall_s
            .push(now.duration_since(self.last_step).as_secs_f64());
        self.last_step = now;
        if closest_gap.is_finite() {
            s.min_distance_m
                .push(closest_gap + 2.0 * scenario.agent_radius);
        }
        let within = after
            .iter()
            .zip(&scenario.agents)
            .filter(|(p, a)| {
                let g = goal_position(scenario, &a.goal);
                distance(p, &g) < scenario.goal_tolerance
            })
            .count();
        s.within_goal.push(within as u32);
        s.stage_cost.push(stage_cost.iter().sum());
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
        let per_agent = self.outcomes(scenario);
        self.cost += terminal_cost;
        let arrived = per_agent.iter().filter(|a| a.arrived).count();
        RunResult {
            schema_version: SCHEMA_VERSION,
            program_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: env!("DSS_GIT_COMMIT").to_string(),
            settings: RunSettings::of(scenario, options),
            resolved_scenario: serde_json::to_value(&scenario.document)
                .unwrap_or(serde_json::Value::Null),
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
            ss: None,
            #[cfg(feature = "ipopt")]
            ipopt: None,
            units: crate::units::RESULT_UNITS.iter().copied().collect(),
            trajectories: self.trajectories,
            series: self.series,
        }
    }

    /// Each agent's outcome from its trajectory and what was recorded about it.
    fn outcomes(&mut self, scenario: &Scenario) -> Vec<AgentOutcome> {
        let finite = |v: f64| v.is_finite().then_some(v);
        let mut per_agent = Vec::new();
        for (a, (traj, spec)) in self.trajectories.iter().zip(&scenario.agents).enumerate() {
            let goal = goal_position(scenario, &spec.goal);
            let error = |p: &[f64; 3]| distance(p, &goal);
            let within = |p: &[f64; 3]| error(p) < scenario.goal_tolerance;
            let end = traj.last().copied().unwrap_or_default();
            // The samples from the last one outside the tolerance on are all within it.
            let arrival_tick = within(&end).then(|| {
                traj.iter()
                    .rposition(|p| !within(p))
                    .map_or(0, |t| t as u32 + 1)
            });
            per_agent.push(AgentOutcome {
                id: a,
                final_error: error(&end),
                arrived: within(&end),
                arrival_tick,
                min_separation_agents_m: finite(self.min_agents[a]),
                min_separation_obstacles_m: finite(self.min_obstacles[a]),
                collisions_with_agents: std::mem::take(&mut self.agent_events[a]),
                collisions_with_obstacles: std::mem::take(&mut self.obstacle_events[a]),
                ss: None,
                dropped_copies: None,
                heard: None,
                #[cfg(feature = "ipopt")]
                ipopt: None,
            });
        }
        per_agent
    }
}

/// The distance between two points (m).
fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
