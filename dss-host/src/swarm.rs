//! The swarm simulator: N agent cores stepped in parallel (rayon), joined only by a transport.
//!
//! Distributed mode, per tick: every agent's core runs the tick's phases on its own
//! [`TickDriver`] (dss-core's phase order: state out, neighbours, then per ADMM round local
//! update and copies out, global update and global out, dual update), all agents up to the next
//! exchange in parallel, then one radio exchange. Agents compute in parallel; the radio runs
//! alone, in agent order, with its own seeded stream, so a run is the same whatever the thread
//! count.
//! Centralised mode runs one stochastic search over the joint controls of all agents.
//!
//! Agent faults (scenario `[[faults]]`, distributed mode; the centralised mode has no per-agent
//! cores and leaves them out): at its tick a faulty robot brakes to a standstill
//! (`Dynamics::stopped`), its core stops computing, sending and hearing; a crashed one stays so,
//! a rebooting one comes back after `down_ticks` with a fresh core (as after power-on) and
//! rejoins. Its neighbours see it fall silent and keep clear of its last heard position
//! (`dss_core::AgentConfig::silent_hold`).
//!
//! Every agent keeps its own tick clock ([`TickSync`]), fed with the header of every frame that
//! passed its checks. The swarm starts synced at tick 0; a rebooted agent's clock starts over,
//! unsynced, as a real robot's does: it listens for a tick ([`InboxCounters::listened`]), adopts
//! the tick a quorum of [`SYNC_QUORUM`] distinct senders was heard at, and runs again from the
//! next one ([`HeardBy::rejoined_at`]).

pub use crate::config::MSG_CAPACITY;
use crate::metrics::{HeardBy, InboxCounters, Metrics, RunResult, SsCounters};
use crate::radio::ranks::{block, gather, Group, Ranked, Reader, Writer};
use crate::radio::{check_frame, Delivered, Radio, RadioCounters, Transport};
pub use crate::scenario::RunOptions;
use crate::scenario::{
    FaultKind, Mode, Scenario, ShapeKind, Solver, System, MAX_AGENTS_CENTRALIZED, MAX_OBSTACLES,
    MAX_SAMPLES,
};
use crate::series::{AgentTick, Plan, RoundResidual, TickSs};
use dss_core::msg::{encode, encode_auth, max_encoded_auth_len, Header, Message, SwarmKey};
use dss_core::{
    Agent, AgentConfig, ControlBounds, Dubins, Dynamics, Encoding, Inbox, InboxError, Interaction,
    JointMpc, Link, NoiseKey, Obstacle, Phase, Quadcopter, ReplayGuard, Scalar, Selection, Shape,
    ShapeParams, SsConfig, SyncEvent, TickDriver, TickReport, TickSync, TrackingCost, Trajectory,
    Unicycle,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::convert::Infallible;
use std::time::Instant;

/// Horizon capacity.
const H: usize = crate::scenario::MAX_HORIZON;
/// Blocks: the agent plus at most 8 neighbours.
const B: usize = crate::scenario::MAX_NEIGHBOURS + 1;
/// Largest frame: a message of capacity MSG_CAPACITY with a MAC tag.
const FRAME: usize = max_encoded_auth_len(MSG_CAPACITY);
/// Senders each agent's replay guard holds: at least every agent it can hear in one tick
/// (more, and the excess are refused as `GuardFull` until the next tick).
pub const GUARD_SENDERS: usize = 128;
/// Distinct senders a rebooted agent must hear at (or after) a tick before its clock adopts it:
/// two, so that a single sender (a replayed old frame passes the MAC) cannot set it; one in a
/// swarm of two.
pub const SYNC_QUORUM: u8 = 2;
/// Ticks a rebooted agent listens for a quorum before it starts on its own (a robot out of
/// everyone's range still drives; it catches up when it meets a quorum).
pub const SYNC_PATIENCE: u32 = 20;
/// Senders an agent's clock counts per tick (more than the quorum needs).
const SYNC_SENDERS: usize = 8;

/// An agent's tick clock.
type Clock = TickSync<SYNC_SENDERS>;

type SwarmAgent<D, const NX: usize, const NU: usize> =
    Agent<f32, D, NX, NU, MAX_OBSTACLES, B, H, MAX_SAMPLES>;
type CentralizedPlanner<D, const NX: usize, const NU: usize> =
    JointMpc<f32, D, NX, NU, MAX_OBSTACLES, MAX_AGENTS_CENTRALIZED, H, MAX_SAMPLES>;

/// The most worker threads a run takes (`RunOptions::threads`, `--threads`): each reserves a
/// 16 MiB stack, and past the machine's cores more threads only add overhead (results do not
/// depend on the count).
pub const MAX_THREADS: usize = 256;

/// Called after each tick with (ticks done, ticks in all).
pub type Progress<'a> = &'a (dyn Fn(u32, u32) + Sync);

/// Whether `scn` can run in `mode`, and why not: the centralised mode has no agent faults (they
/// crash per-agent cores) and a bounded agent count ([`crate::table::unsupported`]).
pub fn runnable(scn: &Scenario, mode: Mode) -> Result<(), String> {
    let method_keys = scn.interaction != Default::default()
        || scn.approach_radius.is_some()
        || scn.avoid_globals
        || scn.escape_contacts;
    if scn.solver == Solver::Ipopt && method_keys {
        return Err(format!(
            "{}: the IPOPT baseline plans the paper's problem: run it with --paper, or without [interaction], approach_radius, avoid_globals and escape_contacts",
            scn.name
        ));
    }
    if mode == Mode::Centralized && !scn.faults.is_empty() {
        return Err(format!(
            "{} has agent faults, which need the distributed mode (a centralized planner has no per-agent cores to crash)",
            scn.name
        ));
    }
    crate::table::unsupported(scn, mode).map_or(Ok(()), Err)
}

/// Runs a scenario.
pub fn run(scenario: &Scenario, options: &RunOptions, progress: Progress) -> RunResult {
    run_with_plans(scenario, options, &[], progress)
}

/// Runs a scenario and records every agent's planned trajectory at `plan_ticks`
/// ([`crate::series::Series::plans`]); the run itself is the same as [`run`]'s.
pub fn run_with_plans(
    scenario: &Scenario,
    options: &RunOptions,
    plan_ticks: &[u32],
    progress: Progress,
) -> RunResult {
    run_job(Job {
        scenario,
        options,
        plan_ticks,
        progress,
        group: None,
    })
}

/// Runs a scenario in the distributed mode split over the ranks of `group`, this process
/// stepping its block of agents ([`crate::radio::ranks`]); every rank calls it with the same
/// arguments and gets the whole run's result, the same as [`run_with_plans`] gives (timing
/// aside) whatever the number of ranks.
pub fn run_ranked(
    scenario: &Scenario,
    options: &RunOptions,
    plan_ticks: &[u32],
    progress: Progress,
    group: &dyn Group,
) -> RunResult {
    assert_eq!(
        options.mode,
        Mode::Distributed,
        "only the distributed mode has per-agent cores to split over ranks"
    );
    assert!(
        scenario.solver != Solver::Ipopt,
        "the IPOPT baseline runs in one process (its solves share MUMPS's global state)"
    );
    run_job(Job {
        scenario,
        options,
        plan_ticks,
        progress,
        group: Some(group),
    })
}

fn run_job(job: Job) -> RunResult {
    let Job {
        scenario, options, ..
    } = job;
    // The run executes on the pool's threads, whose default stack (2 MiB) the centralised
    // joint rollout of 64 quadcopters nearly fills (its lane state alone is 49 KB per copy, and
    // an address-sanitised build overflowed it); 16 MiB is reserved, not committed.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.max(1))
        .stack_size(16 << 20)
        .build()
        .expect("a thread pool");
    pool.install(|| match scenario.system {
        System::Unicycle => run_system::<Unicycle, 3, 2>(Unicycle, job),
        System::Dubins => run_system::<Dubins, 4, 2>(Dubins, job),
        System::Quadcopter => run_system::<Quadcopter<f32>, 12, 4>(Quadcopter::default(), job),
    })
}

/// The first `N` values of `v` as `f32` (zeros past its end).
pub(crate) fn arr<const N: usize>(v: &[f64]) -> [f32; N] {
    core::array::from_fn(|k| v.get(k).copied().unwrap_or(0.0) as f32)
}

/// The shape function of `optimizer` with the scenario's parameters: MPPI's temperature by
/// effective sample size when the scenario sets `search.mppi_ess`.
pub fn shape(scenario: &Scenario, optimizer: ShapeKind) -> Shape<f32> {
    if let (ShapeKind::Mppi, Some(ess)) = (optimizer, scenario.mppi_ess) {
        return Shape::MppiEss { ess: ess as f32 };
    }
    let params = ShapeParams {
        q: scenario.tsallis_q as f32,
        elite: scenario.elite as f32,
        ..ShapeParams::with_eta(scenario.mppi_eta as f32)
    };
    Shape::new(optimizer, &params)
}

fn tracking_cost<const NX: usize, const NU: usize>(
    scenario: &Scenario,
    goal: &[f64],
) -> TrackingCost<f32, NX, NU, MAX_OBSTACLES> {
    let mut cost = paper_cost(scenario, goal);
    cost.agent_radius = scenario.agent_radius as f32;
    for o in &scenario.obstacles {
        let obstacle = match o.z {
            None => Obstacle::Circle {
                center: [o.center[0] as f32, o.center[1] as f32],
                radius: o.radius as f32,
            },
            Some([z_min, z_max]) => Obstacle::Cylinder {
                center: [o.center[0] as f32, o.center[1] as f32],
                radius: o.radius as f32,
                z_min: z_min as f32,
                z_max: z_max as f32,
            },
        };
        // The scenario holds at most MAX_OBSTACLES (checked when it was read).
        let _ = cost.add_obstacle(obstacle);
    }
    cost
}

fn ss_config<const NU: usize>(
    scenario: &Scenario,
    optimizer: ShapeKind,
    iterations: usize,
) -> SsConfig<f32, NU> {
    let mut ss = SsConfig::new(
        scenario.samples,
        scenario.horizon,
        iterations,
        arr(&scenario.sigma),
    );
    ss.shape = shape(scenario, optimizer);
    ss.bounds = Some(ControlBounds {
        lower: arr(&scenario.lower),
        upper: arr(&scenario.upper),
    });
    ss
}

/// What to run: the scenario, the run's settings, the ticks whose plans are recorded, the
/// progress callback, and the ranks the run is split over (`None`: this process alone).
#[derive(Clone, Copy)]
struct Job<'a> {
    scenario: &'a Scenario,
    options: &'a RunOptions,
    plan_ticks: &'a [u32],
    progress: Progress<'a>,
    group: Option<&'a dyn Group>,
}

/// A model the run can plan for: with the feature `ipopt`, one the IPOPT baseline plans with
/// too (every model of [`System`]).
#[cfg(feature = "ipopt")]
pub(crate) trait Planned<const NX: usize, const NU: usize>:
    crate::ipopt::Model<NX, NU>
{
}
#[cfg(feature = "ipopt")]
impl<T: crate::ipopt::Model<NX, NU>, const NX: usize, const NU: usize> Planned<NX, NU> for T {}
/// A model the run can plan for.
#[cfg(not(feature = "ipopt"))]
pub(crate) trait Planned<const NX: usize, const NU: usize> {}
#[cfg(not(feature = "ipopt"))]
impl<T, const NX: usize, const NU: usize> Planned<NX, NU> for T {}

fn run_system<D, const NX: usize, const NU: usize>(dynamics: D, job: Job) -> RunResult
where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    let Job {
        scenario,
        options,
        plan_ticks,
        progress,
        group,
    } = job;
    let started = Instant::now();
    let mut states: Vec<[f32; NX]> = scenario.agents.iter().map(|a| arr(&a.start)).collect();
    let mut metrics = Metrics::new(
        scenario,
        &states
            .iter()
            .map(|x| position(&dynamics, x))
            .collect::<Vec<_>>(),
    );
    let world = World {
        dynamics: &dynamics,
        scenario,
        options,
        plan_ticks,
        progress,
        group,
    };
    #[cfg(feature = "ipopt")]
    let mut ipopt = None;
    let (radio_counters, inbox, stations, ss) = match options.mode {
        Mode::Distributed => {
            #[cfg(feature = "ipopt")]
            let mut counters = crate::ipopt::IpoptCounters::default();
            let (radio, inbox, stations) = run_distributed(
                &world,
                &mut states,
                &mut metrics,
                #[cfg(feature = "ipopt")]
                &mut counters,
            );
            let mut ss = SsCounters::default();
            stations.iter().for_each(|s| ss.merge(&s.ss));
            #[cfg(feature = "ipopt")]
            if scenario.solver == Solver::Ipopt {
                ipopt = Some(counters);
            }
            (radio, Some(inbox), stations, Some(ss))
        }
        #[cfg(feature = "ipopt")]
        Mode::Centralized if scenario.solver == Solver::Ipopt => {
            ipopt = Some(run_centralized_ipopt(&world, &mut states, &mut metrics));
            (RadioCounters::default(), None, Vec::new(), None)
        }
        Mode::Centralized => {
            let ss = run_centralized(&world, &mut states, &mut metrics);
            (RadioCounters::default(), None, Vec::new(), Some(ss))
        }
    };
    let terminal: f64 = states
        .iter()
        .zip(&scenario.agents)
        .map(|(x, a)| paper_cost::<NX, NU, 0>(scenario, &a.goal).terminal(x) as f64)
        .sum();
    let mut result = metrics.finish(
        scenario,
        options,
        started.elapsed().as_secs_f64(),
        radio_counters,
        inbox.map_or(0, |i| i.rejected()),
        terminal,
    );
    result.inbox = inbox;
    result.ss = ss;
    for (a, s) in result.per_agent.iter_mut().zip(stations) {
        a.ss = Some(s.ss);
        a.dropped_copies = Some(s.dropped_copies);
        a.heard = Some(s.heard);
        #[cfg(feature = "ipopt")]
        if let Some(c) = s.ipopt {
            // The local updates were IPOPT's: no stochastic search to count.
            a.ss = None;
            a.ipopt = Some(c);
        }
    }
    #[cfg(feature = "ipopt")]
    if ipopt.is_some() {
        result.optimizer = scenario.optimizer_name().to_string();
        result.settings.optimizer = result.optimizer.clone();
        result.ss = None;
        result.ipopt = ipopt;
    }
    result
}

/// What a run steps: the robot model, the scenario and the run's settings.
struct World<'a, D> {
    dynamics: &'a D,
    scenario: &'a Scenario,
    options: &'a RunOptions,
    /// The ticks at which every agent's planned trajectory is recorded.
    plan_ticks: &'a [u32],
    progress: Progress<'a>,
    /// The ranks the run is split over (`None`: this process alone).
    group: Option<&'a dyn Group>,
}

impl<D> World<'_, D> {
    /// Every agent's planned positions from its state `x` over the plan `controls` (`None`:
    /// down), if `tick` is one of the plan ticks.
    fn plan<'p, const NX: usize, const NU: usize>(
        &self,
        tick: u32,
        agents: impl Iterator<Item = Option<(&'p [f32; NX], &'p [[f32; NU]])>>,
    ) -> Option<Plan>
    where
        D: Dynamics<f32, NX, NU>,
    {
        if !self.plan_ticks.contains(&tick) {
            return None;
        }
        let dt = self.scenario.plan_dt() as f32;
        let paths = agents
            .map(|a| {
                a.map_or_else(Vec::new, |(x, u)| {
                    let t = Trajectory::<f32, NX, NU, H>::rollout(self.dynamics, dt, x, u);
                    let steps = u.len().min(H);
                    std::iter::once(position(self.dynamics, x))
                        .chain(t.x[..steps].iter().map(|x| position(self.dynamics, x)))
                        .collect()
                })
            })
            .collect();
        Some(Plan { tick, paths })
    }
}

/// Agent `i`'s configuration.
pub(crate) fn agent_config<const NU: usize>(
    scenario: &Scenario,
    optimizer: ShapeKind,
    i: usize,
    seed: u64,
) -> AgentConfig<f32, NU> {
    let mut config = AgentConfig::new(
        i as u16,
        ss_config(scenario, optimizer, scenario.ss_iterations),
        scenario.plan_dt() as f32,
    );
    config.ticks_per_step = scenario.ticks_per_step;
    config.interaction = interaction(scenario);
    config.avoid_globals = scenario.avoid_globals;
    if let Some(radius) = scenario.approach_radius {
        config.selection = Selection::Approach {
            radius: radius as f32,
        };
    }
    config.escape_contacts = scenario.escape_contacts;
    config.rounds = scenario.admm_rounds.get(optimizer);
    config.rho = scenario.rho.get(optimizer) as f32;
    config.mu = scenario.mu.get(optimizer) as f32;
    config.neighbour_radius = scenario.neighbour_radius as f32;
    config.safety_margin = scenario.safety_margin as f32;
    config.max_neighbours = scenario.max_neighbours;
    config.silent_hold = scenario.silent_hold;
    config.seed = seed;
    config
}

/// Agent `i`'s core, fresh (as after power-on).
fn new_agent<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    i: usize,
) -> Box<SwarmAgent<D, NX, NU>>
where
    D: Dynamics<f32, NX, NU> + Clone,
{
    let scenario = world.scenario;
    let config = agent_config(scenario, world.options.optimizer, i, world.options.seed);
    let cost = tracking_cost(scenario, &scenario.agents[i].goal);
    let agent = Agent::new(world.dynamics.clone(), cost, config)
        .expect("a validated scenario gives a valid agent");
    Box::new(agent)
}

/// One agent of the distributed swarm with its end of the radio.
struct Station<D, const NX: usize, const NU: usize> {
    agent: Box<SwarmAgent<D, NX, NU>>,
    driver: TickDriver<f32>,
    guard: Box<ReplayGuard<GUARD_SENDERS>>,
    /// Frames sent since the last exchange.
    outbox: Vec<Vec<u8>>,
    /// What became of the frames it heard, over the run.
    counters: InboxCounters,
    /// Its local updates, over the run.
    ss: SsCounters,
    /// Its local updates of this tick.
    tick_ss: TickSs,
    /// Copies dropped by its cores before the current one (reboots).
    dropped_copies: u32,
    /// This tick's ADMM residuals, per round.
    residuals: Vec<RoundResidual>,
    /// Its global of the round before in this tick (for the dual residual).
    last_global: Option<Trajectory<f32, NX, NU, H>>,
    /// Its tick clock.
    clock: Clock,
    /// The quorum its clock resynchronises with after a reboot.
    quorum: u8,
    /// Per sender: the messages of it this agent accepted, the last tick it did, and those its
    /// replay guard refused for want of room.
    accepted_from: HashMap<u16, Accepted>,
    /// The ticks it rejoined at after a reboot.
    rejoined_at: Vec<u32>,
    /// Its IPOPT local solver, when the scenario's solver is IPOPT (distributed IPOPT: its
    /// core's local updates are IPOPT's, every other phase the core's own).
    #[cfg(feature = "ipopt")]
    ipopt: Option<crate::ipopt::LocalIpopt<D, NX, NU>>,
}

/// The messages of one sender that one receiver accepted, and those its full guard refused.
#[derive(Clone, Copy, Debug, Default)]
struct Accepted {
    messages: u64,
    last_tick: u32,
    guard_full: u64,
}

/// What one station did over a run, for its `per_agent` entry.
struct StationSummary {
    ss: SsCounters,
    dropped_copies: u32,
    heard: HeardBy,
    /// Its IPOPT solves (distributed IPOPT).
    #[cfg(feature = "ipopt")]
    ipopt: Option<crate::ipopt::IpoptCounters>,
}

impl<D: Dynamics<f32, NX, NU> + Planned<NX, NU>, const NX: usize, const NU: usize>
    Station<D, NX, NU>
{
    /// Agent `i` with a fresh core and radio end.
    fn new(world: &World<D>, i: usize) -> Self
    where
        D: Clone,
    {
        let quorum = SYNC_QUORUM.min(world.scenario.agents.len().saturating_sub(1) as u8);
        Station {
            agent: new_agent(world, i),
            driver: TickDriver::new(),
            guard: Box::default(),
            outbox: Vec::new(),
            counters: InboxCounters::default(),
            ss: SsCounters::default(),
            tick_ss: TickSs::default(),
            dropped_copies: 0,
            residuals: Vec::new(),
            last_global: None,
            clock: Clock::synced(0, quorum, SYNC_PATIENCE),
            quorum,
            accepted_from: HashMap::new(),
            rejoined_at: Vec::new(),
            #[cfg(feature = "ipopt")]
            ipopt: (world.scenario.solver == Solver::Ipopt).then(|| {
                let scenario = world.scenario;
                crate::ipopt::LocalIpopt::new(
                    world.dynamics.clone(),
                    crate::ipopt::settings(scenario),
                    crate::ipopt::limits(scenario),
                    arr64(&scenario.agents[i].goal),
                )
            }),
        }
    }

    /// Starts the tick's records: its solver status, and `rounds` rounds of residuals, none
    /// run yet.
    fn begin_tick(&mut self, rounds: usize) {
        #[cfg(feature = "ipopt")]
        if let Some(local) = &mut self.ipopt {
            local.begin_tick();
        }
        self.tick_ss = TickSs::default();
        self.residuals.clear();
        self.residuals.resize(rounds, RoundResidual::default());
        self.last_global = None;
    }

    /// The dual residual of `round`: how far its global moved since the round before, scaled
    /// by the penalties (`rho`, `mu`).
    fn record_dual_residual(&mut self, round: u16) {
        let global = *self.agent.global();
        if let (Some(last), Some(slot)) =
            (&self.last_global, self.residuals.get_mut(round as usize))
        {
            let config = self.agent.config();
            let (rho, mu) = (config.rho as f64, config.mu as f64);
            let steps = config.ss.horizon.min(H);
            let sq = |a: &[f32], b: &[f32]| -> f64 {
                a.iter()
                    .zip(b)
                    .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
                    .sum()
            };
            for t in 0..steps {
                slot.dual_states_sq += rho * rho * sq(&global.x[t], &last.x[t]);
                slot.dual_controls_sq += mu * mu * sq(&global.u[t], &last.u[t]);
            }
        }
        self.last_global = Some(global);
    }

    /// Back from a reboot: a fresh core, replay guard and clock (unsynced), as after power-on.
    fn reboot(&mut self, world: &World<D>, i: usize)
    where
        D: Clone,
    {
        self.dropped_copies += self.agent.dropped_copies();
        self.agent = new_agent(world, i);
        *self.guard = ReplayGuard::default();
        self.clock = Clock::rebooted(self.quorum, SYNC_PATIENCE);
    }

    /// Ends a tick of its clock; a clock that adopted the swarm's tick is a rejoin.
    fn end_tick(&mut self) {
        if let SyncEvent::Joined { .. } | SyncEvent::CaughtUp { .. } = self.clock.end_period() {
            self.rejoined_at.extend(self.clock.tick());
        }
    }

    /// Its core, its tick driver and its end of the radio for the stretch of its tick that
    /// hears `delivered`.
    fn parts<'a>(
        &'a mut self,
        delivered: &'a Delivered,
        air: Air<'a>,
    ) -> (
        &'a mut SwarmAgent<D, NX, NU>,
        &'a mut TickDriver<f32>,
        RadioLink<'a>,
    ) {
        let link = RadioLink {
            air,
            delivered,
            outbox: &mut self.outbox,
            guard: &mut self.guard,
            counters: &mut self.counters,
            ss: &mut self.ss,
            tick_ss: &mut self.tick_ss,
            residuals: &mut self.residuals,
            clock: &mut self.clock,
            accepted_from: &mut self.accepted_from,
        };
        (&mut self.agent, &mut self.driver, link)
    }

    /// Starts its tick at its clock's tick from the true state `x`.
    fn begin(&mut self, rounds: usize, x: &[f32; NX], air: Air) {
        self.begin_tick(rounds);
        let tick = self
            .clock
            .tick()
            .expect("a running agent's clock is synced");
        let nothing = Delivered::default();
        let (agent, driver, mut link) = self.parts(&nothing, air);
        driver
            .begin(agent, &mut link, tick, x)
            .expect("true states are finite");
    }

    /// Unsynced after a reboot: reads the headers of what it heard for its clock only.
    fn listen(&mut self, delivered: &Delivered, air: Air) {
        for f in delivered.iter() {
            match check_frame(f, air.key).and_then(|frame| frame.front()) {
                Ok(front) => {
                    self.clock.hear(&front.header);
                    self.counters.listened += 1;
                }
                Err(e) => self.counters.refused(e),
            }
        }
    }

    /// Its SS counters and the copies its cores dropped, over the run.
    fn summary(&self) -> StationSummary {
        StationSummary {
            ss: self.ss,
            dropped_copies: self.dropped_copies + self.agent.dropped_copies(),
            heard: HeardBy {
                rejoined_at: self.rejoined_at.clone(),
                ..HeardBy::default()
            },
            #[cfg(feature = "ipopt")]
            ipopt: self.ipopt.as_ref().map(|l| l.counters().clone()),
        }
    }

    /// Runs this agent's tick up to its next exchange (or its end), hearing `delivered` first.
    fn advance(&mut self, delivered: &Delivered, air: Air) -> Phase {
        // Out of the station while its parts are lent to the driver, back in after.
        #[cfg(feature = "ipopt")]
        let mut ipopt = self.ipopt.take();
        let (agent, driver, mut link) = self.parts(delivered, air);
        let id = agent.id();
        let stepped = match () {
            #[cfg(feature = "ipopt")]
            () if ipopt.is_some() => {
                let local = ipopt.as_mut().expect("checked");
                driver.advance(&mut agent.solving_with(local), &mut link)
            }
            () => driver.advance(agent, &mut link),
        };
        #[cfg(feature = "ipopt")]
        {
            self.ipopt = ipopt;
        }
        let phase = match stepped {
            Ok(phase) => phase,
            Err(e) => panic!("agent {id}: {e}"),
        };
        if let Phase::GlobalOut { round } = phase {
            self.record_dual_residual(round);
        }
        phase
    }
}

/// The distributed swarm: every agent's core on its [`TickDriver`], the radio exchanging
/// between the phases. Returns the radio's and the inboxes' counters, and per agent its SS
/// counters and dropped copies.
fn run_distributed<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    states: &mut [[f32; NX]],
    metrics: &mut Metrics,
    #[cfg(feature = "ipopt")] ipopt: &mut crate::ipopt::IpoptCounters,
) -> (RadioCounters, InboxCounters, Vec<StationSummary>)
where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    let (dynamics, scenario) = (world.dynamics, world.scenario);
    let encoding = if scenario.quantised {
        Encoding::Quantised
    } else {
        Encoding::Plain
    };
    let agents = scenario.agents.len();
    // The agents whose cores this process steps: all, or its rank's block.
    let mine = world
        .group
        .map_or(0..agents, |g| block(agents, g.rank(), g.size()));
    let lo = mine.start;
    let mut stations: Vec<Station<D, NX, NU>> =
        mine.clone().map(|i| Station::new(world, i)).collect();
    // Per agent: None while it runs, Some(tick it comes back) while down (u32::MAX: crashed
    // for good).
    let mut down: Vec<Option<u32>> = vec![None; agents];
    let key = scenario
        .radio
        .auth
        .then(|| SwarmKey::new(&scenario.radio.key));
    let air = Air {
        encoding,
        key: key.as_ref(),
    };
    let radio = Radio::new(scenario.radio, agents, world.options.seed);
    let mut radio: Box<dyn Transport + '_> = match world.group {
        None => radio.into_transport(),
        Some(g) => Box::new(Ranked::new(radio.into_transport(), g, mine.clone(), agents)),
    };
    let nothing = Delivered::default();
    // Every tick has the same exchanges, whether or not an agent runs: the radio's clock
    // (latency) counts them.
    let rounds = scenario.admm_rounds.get(world.options.optimizer);
    let exchanges = Phase::exchanges(rounds as u16);
    for tick in 0..scenario.ticks {
        apply_faults(world, tick, &mine, &mut down, states, &mut stations);
        // Up: not down (it hears); running: up with its clock synced (it runs the tick).
        let up: Vec<bool> = down.iter().map(Option::is_none).collect();
        let synced = share(
            world.group,
            stations.iter().map(|s| s.clock.is_synced()).collect(),
            |w, &b| w.u32(b as u32),
            |r| r.u32() != 0,
        );
        let running: Vec<bool> = synced
            .iter()
            .zip(&up)
            .map(|(&synced, &up)| up && synced)
            .collect();
        let positions: Vec<[f64; 3]> = states.iter().map(|x| position(dynamics, x)).collect();
        radio.at_positions(&positions);
        on_running(&mut stations, &running[mine.clone()], |k, s| {
            s.begin(rounds, &states[lo + k], air)
        });
        for k in 0..=exchanges {
            let phases = if k == 0 {
                on_running(&mut stations, &running[mine.clone()], |_, s| {
                    Some(s.advance(&nothing, air))
                })
            } else {
                hear(&mut *radio, &mut stations, lo, &up[mine.clone()], air)
            };
            debug_assert!(phases
                .iter()
                .flatten()
                .all(|p| p.awaits_exchange() == (k < exchanges)));
            if k == exchanges {
                break;
            }
            for (k, s) in stations.iter_mut().enumerate() {
                for f in s.outbox.drain(..) {
                    radio.send(lo + k, &f, &positions);
                }
            }
            radio.end_phase();
        }
        #[cfg(feature = "ipopt")]
        add_ipopt_solves(&mut stations, &running[mine.clone()], ipopt);
        let local = local_records(world, tick, &stations, &running[mine.clone()]);
        let records = share(world.group, local, AgentRecord::write, AgentRecord::read);
        let controls: Vec<Option<[f32; NU]>> = records.iter().map(|r| r.control).collect();
        let solves: Vec<Option<TickSs>> = records.iter().map(|r| r.solve).collect();
        record_tick(world, tick, &records, &running, states, metrics);
        step_all(dynamics, scenario, states, &controls, &solves, metrics);
        on_running(&mut stations, &up[mine.clone()], |_, s| s.end_tick());
        (world.progress)(tick + 1, scenario.ticks);
    }
    let (inbox, summaries) = station_ends(world, &stations);
    (radio.counters(), inbox, summaries)
}

/// At the end of the run: every agent's inbox counters summed, and each agent's summary, in
/// agent order (every rank's, with a group).
fn station_ends<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    stations: &[Station<D, NX, NU>],
) -> (InboxCounters, Vec<StationSummary>)
where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    let local = stations
        .iter()
        .map(|s| StationEnd {
            summary: s.summary(),
            counters: s.counters,
            accepted_from: s.accepted_from.iter().map(|(&k, &a)| (k, a)).collect(),
        })
        .collect();
    let ends = share(world.group, local, StationEnd::write, StationEnd::read);
    let mut inbox = InboxCounters::default();
    for e in &ends {
        inbox.add(&e.counters);
    }
    (inbox, summaries(ends))
}

/// The agent faults of `tick`: an agent that crashes or reboots stops and is marked down (until
/// the tick it comes back, `u32::MAX` for good); an agent whose down time ends at `tick`
/// reboots (its station, if this process steps it) and is up again.
fn apply_faults<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    tick: u32,
    mine: &core::ops::Range<usize>,
    down: &mut [Option<u32>],
    states: &mut [[f32; NX]],
    stations: &mut [Station<D, NX, NU>],
) where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    for f in world.scenario.faults.iter().filter(|f| f.tick == tick) {
        down[f.agent] = Some(match f.kind {
            FaultKind::Crash => u32::MAX,
            FaultKind::Reboot => tick.saturating_add(f.down_ticks),
        });
        states[f.agent] = world.dynamics.stopped(&states[f.agent]);
    }
    for i in 0..down.len() {
        if down[i] == Some(tick) {
            if mine.contains(&i) {
                stations[i - mine.start].reboot(world, i);
            }
            down[i] = None;
        }
    }
}

/// The tick's IPOPT solves, every running agent's, into `ipopt`: a tick with one not
/// converged is a tick not solved.
#[cfg(feature = "ipopt")]
fn add_ipopt_solves<D, const NX: usize, const NU: usize>(
    stations: &mut [Station<D, NX, NU>],
    running: &[bool],
    ipopt: &mut crate::ipopt::IpoptCounters,
) where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    let mut solves = Vec::new();
    for (s, _) in stations.iter_mut().zip(running).filter(|(_, &r)| r) {
        if let Some(local) = &mut s.ipopt {
            solves.extend_from_slice(local.end_tick());
        }
    }
    if !solves.is_empty() {
        ipopt.add_tick(&solves);
    }
}

/// What this process's stations did in `tick`, in agent order (`running`: whether each ran).
fn local_records<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    tick: u32,
    stations: &[Station<D, NX, NU>],
    running: &[bool],
) -> Vec<AgentRecord<NU>>
where
    D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Clone + Send + Sync,
{
    let by_ss = world.scenario.solver == Solver::Ss;
    let plan_tick = world.plan_ticks.contains(&tick);
    stations
        .iter()
        .zip(running)
        .map(|(s, &run)| AgentRecord {
            control: run.then(|| s.agent.control()),
            solve: (run && by_ss).then_some(s.tick_ss),
            residuals: s.residuals.clone(),
            plan: (run && plan_tick).then(|| s.agent.plan().to_vec()),
        })
        .collect()
}

/// `local` (this process's agents, in order) alone, or with `group` every rank's, in agent
/// order: what each rank must know of the agents the others step.
fn share<T>(
    group: Option<&dyn Group>,
    local: Vec<T>,
    write: impl Fn(&mut Writer, &T),
    read: impl Fn(&mut Reader) -> T,
) -> Vec<T> {
    match group {
        None => local,
        Some(g) => gather(g, &local, write, read),
    }
}

/// What one agent did in a tick, for the swarm's records: its control and solver status
/// (`None`: it did not run), its ADMM residuals, and at a plan tick its plan.
struct AgentRecord<const NU: usize> {
    control: Option<[f32; NU]>,
    solve: Option<TickSs>,
    residuals: Vec<RoundResidual>,
    plan: Option<Vec<[f32; NU]>>,
}

impl<const NU: usize> AgentRecord<NU> {
    fn write(w: &mut Writer, r: &Self) {
        write_option(w, &r.control, |w, u| u.iter().for_each(|&v| w.f32(v)));
        write_option(w, &r.solve, |w, s| {
            write_option(w, &s.best_cost, |w, &c| w.f32(c));
            w.u32(s.rejected_samples);
            w.u32(s.skipped_iterations);
        });
        w.u32(r.residuals.len() as u32);
        for x in &r.residuals {
            w.f64(x.primal_states_sq);
            w.f64(x.primal_controls_sq);
            w.f64(x.dual_states_sq);
            w.f64(x.dual_controls_sq);
        }
        write_option(w, &r.plan, |w, p| {
            w.u32(p.len() as u32);
            p.iter().flatten().for_each(|&v| w.f32(v));
        });
    }

    fn read(r: &mut Reader) -> Self {
        let control = read_option(r, |r| core::array::from_fn(|_| r.f32()));
        let solve = read_option(r, |r| TickSs {
            best_cost: read_option(r, |r| r.f32()),
            rejected_samples: r.u32(),
            skipped_iterations: r.u32(),
        });
        let residuals = (0..r.u32())
            .map(|_| RoundResidual {
                primal_states_sq: r.f64(),
                primal_controls_sq: r.f64(),
                dual_states_sq: r.f64(),
                dual_controls_sq: r.f64(),
            })
            .collect();
        let plan = read_option(r, |r| {
            (0..r.u32())
                .map(|_| core::array::from_fn(|_| r.f32()))
                .collect()
        });
        AgentRecord {
            control,
            solve,
            residuals,
            plan,
        }
    }
}

/// What one station did over the run: its summary, its inbox counters, and per sender what it
/// accepted.
struct StationEnd {
    summary: StationSummary,
    counters: InboxCounters,
    accepted_from: Vec<(u16, Accepted)>,
}

impl StationEnd {
    fn write(w: &mut Writer, e: &Self) {
        let ss = &e.summary.ss;
        for v in [
            ss.solves,
            ss.failed_solves,
            ss.iterations,
            ss.skipped_iterations,
            ss.rejected_samples,
            ss.best_in_collision,
        ] {
            w.u64(v);
        }
        w.u32(e.summary.dropped_copies);
        let rejoined = &e.summary.heard.rejoined_at;
        w.u32(rejoined.len() as u32);
        rejoined.iter().for_each(|&t| w.u32(t));
        let c = &e.counters;
        for v in [
            c.accepted,
            c.not_for_me,
            c.stale,
            c.rejected_auth,
            c.rejected_replay,
            c.rejected_duplicate,
            c.guard_full,
            c.rejected_crc,
            c.rejected_malformed,
            c.rejected_inbox,
            c.listened,
            c.while_down,
        ] {
            w.u64(v);
        }
        w.u32(e.accepted_from.len() as u32);
        for (sender, a) in &e.accepted_from {
            w.u32(*sender as u32);
            w.u64(a.messages);
            w.u32(a.last_tick);
            w.u64(a.guard_full);
        }
    }

    fn read(r: &mut Reader) -> Self {
        let ss = SsCounters {
            solves: r.u64(),
            failed_solves: r.u64(),
            iterations: r.u64(),
            skipped_iterations: r.u64(),
            rejected_samples: r.u64(),
            best_in_collision: r.u64(),
        };
        let dropped_copies = r.u32();
        let rejoined_at = (0..r.u32()).map(|_| r.u32()).collect();
        let counters = InboxCounters {
            accepted: r.u64(),
            not_for_me: r.u64(),
            stale: r.u64(),
            rejected_auth: r.u64(),
            rejected_replay: r.u64(),
            rejected_duplicate: r.u64(),
            guard_full: r.u64(),
            rejected_crc: r.u64(),
            rejected_malformed: r.u64(),
            rejected_inbox: r.u64(),
            listened: r.u64(),
            while_down: r.u64(),
        };
        let accepted_from = (0..r.u32())
            .map(|_| {
                let sender = r.u32() as u16;
                let messages = r.u64();
                (
                    sender,
                    Accepted {
                        messages,
                        last_tick: r.u32(),
                        guard_full: r.u64(),
                    },
                )
            })
            .collect();
        StationEnd {
            summary: StationSummary {
                ss,
                dropped_copies,
                heard: HeardBy {
                    rejoined_at,
                    ..HeardBy::default()
                },
                #[cfg(feature = "ipopt")]
                ipopt: None,
            },
            counters,
            accepted_from,
        }
    }
}

fn write_option<T>(w: &mut Writer, v: &Option<T>, f: impl Fn(&mut Writer, &T)) {
    w.u32(v.is_some() as u32);
    if let Some(v) = v {
        f(w, v);
    }
}

fn read_option<T>(r: &mut Reader, f: impl Fn(&mut Reader) -> T) -> Option<T> {
    (r.u32() != 0).then(|| f(r))
}

/// Every station's summary, with how the others heard it.
fn summaries(ends: Vec<StationEnd>) -> Vec<StationSummary> {
    let accepted: Vec<Vec<(u16, Accepted)>> =
        ends.iter().map(|e| e.accepted_from.clone()).collect();
    let mut all: Vec<StationSummary> = ends.into_iter().map(|e| e.summary).collect();
    for (sender, a) in accepted.iter().flatten() {
        if let Some(heard) = all.get_mut(*sender as usize).map(|x| &mut x.heard) {
            heard.accepted_by_others += a.messages;
            heard.guard_full_by_others += a.guard_full;
            if a.messages > 0 {
                heard.last_accepted_tick = heard.last_accepted_tick.max(Some(a.last_tick));
            }
        }
    }
    all
}

/// The series of a distributed tick: the swarm's ADMM residuals per round (over the agents that
/// ran) and, at a plan tick, every agent's plan.
fn record_tick<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    tick: u32,
    records: &[AgentRecord<NU>],
    running: &[bool],
    states: &[[f32; NX]],
    metrics: &mut Metrics,
) where
    D: Dynamics<f32, NX, NU>,
{
    let rounds = records.iter().map(|r| r.residuals.len()).max().unwrap_or(0);
    let mut swarm = vec![RoundResidual::default(); rounds];
    for r in records
        .iter()
        .zip(running)
        .filter(|(_, &run)| run)
        .map(|(r, _)| r)
    {
        for (sum, x) in swarm.iter_mut().zip(&r.residuals) {
            sum.add(x);
        }
    }
    let agents = records
        .iter()
        .zip(states)
        .map(|(r, x)| r.plan.as_deref().map(|p| (x, p)));
    let plan = world.plan(tick, agents);
    let series = metrics.series_mut();
    series.residuals.push(swarm);
    series.plans.extend(plan);
}

/// Receivers the radio reassembles (and whose messages it holds) at a time.
const HEARING_BATCH: usize = 64;

/// The next phase of every agent of this process (the first is agent `lo`) after the exchange
/// that ended: the radio's receivers are read a
/// batch at a time, and each batch's running agents advance in parallel on what they heard, so
/// the messages of one batch only are held at once.
fn hear<D: Dynamics<f32, NX, NU> + Planned<NX, NU> + Send, const NX: usize, const NU: usize>(
    radio: &mut dyn Transport,
    stations: &mut [Station<D, NX, NU>],
    lo: usize,
    up: &[bool],
    air: Air,
) -> Vec<Option<Phase>> {
    let mut phases = Vec::with_capacity(stations.len());
    let batches = stations
        .chunks_mut(HEARING_BATCH)
        .zip(up.chunks(HEARING_BATCH));
    for (b, (batch, up)) in batches.enumerate() {
        let first = lo + b * HEARING_BATCH;
        let delivered = radio.receive(first..first + batch.len());
        for ((s, _), heard) in batch
            .iter_mut()
            .zip(up)
            .zip(delivered)
            .filter(|((_, &up), _)| !up)
        {
            s.counters.while_down += heard.len() as u64;
        }
        phases.extend(on_running(batch, up, |i, s| {
            if s.clock.is_synced() {
                Some(s.advance(&delivered[i], air))
            } else {
                s.listen(&delivered[i], air);
                None
            }
        }));
    }
    phases
}

/// The centralised mode: one stochastic search over the joint controls of all agents. Returns
/// what the search did.
fn run_centralized<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    states: &mut [[f32; NX]],
    metrics: &mut Metrics,
) -> SsCounters
where
    D: Dynamics<f32, NX, NU> + Clone,
{
    let (dynamics, scenario, options) = (world.dynamics, world.scenario, world.options);
    let iterations = scenario.centralized_iterations.get(options.optimizer);
    let costs: Vec<TrackingCost<f32, NX, NU, MAX_OBSTACLES>> = scenario
        .agents
        .iter()
        .map(|a| tracking_cost(scenario, &a.goal))
        .collect();
    let mut planner: Box<CentralizedPlanner<D, NX, NU>> = Box::new(
        JointMpc::new(
            dynamics.clone(),
            &costs,
            scenario.plan_dt() as f32,
            scenario.safety_margin as f32,
            ss_config(scenario, options.optimizer, iterations),
        )
        .and_then(|planner| planner.with_planning_step(scenario.ticks_per_step))
        .and_then(|planner| {
            planner.with_interaction(interaction(scenario), scenario.escape_contacts)
        })
        .expect("a validated scenario gives a valid planner"),
    );
    let mut ss = SsCounters::default();
    for tick in 0..scenario.ticks {
        let key = NoiseKey {
            tick,
            ..NoiseKey::new(options.seed)
        };
        // A non-finite joint state would be refused (counted); true states stay finite.
        let solve = planner.solve(states, key);
        ss.add(&solve);
        let mut joint = TickSs::default();
        joint.add(&solve);
        let controls: Vec<Option<[f32; NU]>> = (0..states.len())
            .map(|b| Some(planner.control(b)))
            .collect();
        let agents = states
            .iter()
            .enumerate()
            .map(|(b, x)| Some((x, planner.plan(b))));
        if let Some(plan) = world.plan(tick, agents) {
            metrics.series_mut().plans.push(plan);
        }
        planner.end_tick(tick);
        let solves = vec![Some(joint); states.len()];
        step_all(dynamics, scenario, states, &controls, &solves, metrics);
        (world.progress)(tick + 1, scenario.ticks);
    }
    ss
}

/// The centralised IPOPT baseline (docs/ipopt.md): one program over the joint controls of all
/// agents per tick, solved by IPOPT. Returns what the solves did.
#[cfg(feature = "ipopt")]
fn run_centralized_ipopt<D, const NX: usize, const NU: usize>(
    world: &World<D>,
    states: &mut [[f32; NX]],
    metrics: &mut Metrics,
) -> crate::ipopt::IpoptCounters
where
    D: Dynamics<f32, NX, NU> + crate::ipopt::Model<NX, NU> + Clone,
{
    use crate::ipopt::{limits, settings, IpoptCounters, Planner};
    let (dynamics, scenario) = (world.dynamics, world.scenario);
    let goals = scenario.agents.iter().map(|a| arr64(&a.goal)).collect();
    let mut planner = Planner::new(
        dynamics.clone(),
        settings(scenario),
        limits(scenario),
        goals,
    );
    let mut counters = IpoptCounters::default();
    let no_ss = vec![None; states.len()];
    for tick in 0..scenario.ticks {
        let x0: Vec<[f64; NX]> = states.iter().map(|x| x.map(f64::from)).collect();
        counters.add_tick(&[planner.tick(&x0, &[])]);
        let controls: Vec<Option<[f32; NU]>> = (0..states.len())
            .map(|a| Some(planner.control(a).map(|v| v as f32)))
            .collect();
        let plans: Vec<Vec<[f32; NU]>> = (0..states.len())
            .map(|a| {
                planner
                    .plan(a)
                    .iter()
                    .map(|u| u.map(|v| v as f32))
                    .collect()
            })
            .collect();
        let agents = states.iter().zip(&plans).map(|(x, p)| Some((x, &p[..])));
        if let Some(plan) = world.plan(tick, agents) {
            metrics.series_mut().plans.push(plan);
        }
        // The applied step is dropped when it completes a planning step, as for the SS planner.
        if tick % scenario.ticks_per_step == scenario.ticks_per_step - 1 {
            planner.shift();
        }
        step_all(dynamics, scenario, states, &controls, &no_ss, metrics);
        (world.progress)(tick + 1, scenario.ticks);
    }
    counters
}

/// The first `N` values of `v` (zeros past its end).
#[cfg(feature = "ipopt")]
pub(crate) fn arr64<const N: usize>(v: &[f64]) -> [f64; N] {
    core::array::from_fn(|k| v.get(k).copied().unwrap_or(0.0))
}

/// `f(index, agent)` for every running agent, in parallel; `T::default()` for the others.
fn on_running<A: Send, T: Send + Default>(
    agents: &mut [A],
    running: &[bool],
    f: impl Fn(usize, &mut A) -> T + Sync + Send,
) -> Vec<T> {
    agents
        .par_iter_mut()
        .enumerate()
        .map(|(i, agent)| {
            if running[i] {
                f(i, agent)
            } else {
                T::default()
            }
        })
        .collect()
}

/// The frame of `msg`: plain, or authenticated under `key`.
fn frame<const N: usize>(msg: &Message<N>, key: Option<&SwarmKey>) -> Vec<u8> {
    let mut buf = [0u8; FRAME];
    let n = match key {
        None => encode(msg, &mut buf),
        Some(k) => encode_auth(msg, k, &mut buf),
    }
    .expect("a message of capacity MSG_CAPACITY fits FRAME");
    buf[..n].to_vec()
}

fn position<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    dynamics: &D,
    x: &[f32; NX],
) -> [f64; 3] {
    dynamics.position(x).map(|v| v as f64)
}

/// How messages go on the air: their encoding, and the swarm key if frames are authenticated.
#[derive(Clone, Copy)]
struct Air<'a> {
    encoding: Encoding,
    key: Option<&'a SwarmKey>,
}

/// One agent's end of the radio for one stretch of its tick: it frames what the agent sends
/// (plain, or authenticated) into `outbox`, and feeds what the last exchange `delivered` to it
/// through its replay guard into the agent, counting what became of each; it counts the status
/// of every local update into `ss` (the run) and `tick_ss` (the tick) and the primal residual of every dual update into
/// `residuals`.
struct RadioLink<'a> {
    air: Air<'a>,
    delivered: &'a Delivered,
    outbox: &'a mut Vec<Vec<u8>>,
    guard: &'a mut ReplayGuard<GUARD_SENDERS>,
    counters: &'a mut InboxCounters,
    ss: &'a mut SsCounters,
    /// The agent's local updates of this tick.
    tick_ss: &'a mut TickSs,
    /// This tick's residuals per round: the primal residual of each dual update goes in.
    residuals: &'a mut [RoundResidual],
    /// The agent's clock: the header of every frame that passed its checks goes in.
    clock: &'a mut Clock,
    /// Per sender, what the agent accepted.
    accepted_from: &'a mut HashMap<u16, Accepted>,
}

impl Link<MSG_CAPACITY> for RadioLink<'_> {
    type Error = Infallible;

    fn encoding(&self) -> Encoding {
        self.air.encoding
    }

    fn send(&mut self, msg: &Message<MSG_CAPACITY>) -> Result<(), Infallible> {
        self.outbox.push(frame(msg, self.air.key));
        Ok(())
    }

    fn after<S: Scalar>(&mut self, phase: Phase, report: &TickReport<S>) -> Result<(), Infallible> {
        if let (Phase::Local { .. }, Some(local)) = (phase, &report.local) {
            self.ss.add(local);
            self.tick_ss.add(local);
        }
        if let (Phase::Dual { round }, Some(r)) = (phase, &report.residual) {
            if let Some(slot) = self.residuals.get_mut(round as usize) {
                slot.primal_states_sq += r.states.to_f64().powi(2);
                slot.primal_controls_sq += r.controls.to_f64().powi(2);
            }
        }
        Ok(())
    }

    fn drain<I: Inbox>(&mut self, agent: &mut I) -> Result<(), Infallible> {
        for f in self.delivered.iter() {
            // The front first: a copy meant for another agent (most of what an agent hears)
            // passes the header checks and the guard, and is dropped undecoded.
            let checked = check_frame(f, self.air.key);
            let heard = checked.and_then(|frame| {
                let front = frame.front()?;
                let taken = match front.subject {
                    Some(subject) if subject != agent.id() => agent
                        .admit(&front.header, self.guard)
                        .and(Err(InboxError::NotForMe { subject })),
                    _ => agent.receive_guarded(&frame.decode::<MSG_CAPACITY>()?, self.guard),
                };
                Ok((front.header, taken))
            });
            match heard {
                Ok((header, taken)) => {
                    self.clock.hear(&header);
                    match taken {
                        Ok(()) => self.accepted(&header),
                        Err(InboxError::GuardFull { sender }) => {
                            self.accepted_from.entry(sender).or_default().guard_full += 1;
                        }
                        Err(_) => {}
                    }
                    self.counters.taken(taken);
                }
                Err(e) => self.counters.refused(e),
            }
        }
        Ok(())
    }
}

impl RadioLink<'_> {
    /// Counts a message of `header`'s sender that the agent accepted.
    fn accepted(&mut self, header: &Header) {
        let a = self.accepted_from.entry(header.sender).or_default();
        a.messages += 1;
        a.last_tick = a.last_tick.max(header.tick);
    }
}

/// Steps every agent by its control (`None`: down, it stands still) and records the step: the
/// metrics, and each agent's row of the telemetry with its tick's solver status `solves`.
fn step_all<D: Dynamics<f32, NX, NU>, const NX: usize, const NU: usize>(
    dynamics: &D,
    scenario: &Scenario,
    states: &mut [[f32; NX]],
    controls: &[Option<[f32; NU]>],
    solves: &[Option<TickSs>],
    metrics: &mut Metrics,
) {
    // An agent without a control (down) stands still; it was stopped when it went down.
    let rest = dynamics.rest_control();
    let next: Vec<[f32; NX]> = states
        .iter()
        .zip(controls)
        .map(|(x, u)| match u {
            Some(u) => dynamics.step(x, u, scenario.dt as f32),
            None => *x,
        })
        .collect();
    let applied: Vec<[f32; NU]> = controls.iter().map(|u| u.unwrap_or(rest)).collect();
    let before: Vec<[f64; 3]> = states.iter().map(|x| position(dynamics, x)).collect();
    let after: Vec<[f64; 3]> = next.iter().map(|x| position(dynamics, x)).collect();
    let stage: Vec<f32> = next
        .iter()
        .zip(&applied)
        .zip(&scenario.agents)
        .map(|((x, u), a)| paper_cost::<NX, NU, 0>(scenario, &a.goal).stage(x, u))
        .collect();
    let stage_f64: Vec<f64> = stage.iter().map(|&c| c as f64).collect();
    metrics.record(scenario, &before, &after, &stage_f64);
    let rows = (0..next.len())
        .map(|a| AgentTick {
            up: controls[a].is_some(),
            state: next[a].to_vec(),
            control: applied[a].to_vec(),
            stage_cost: stage[a],
            ss: solves[a],
            ..AgentTick::default()
        })
        .collect();
    metrics.record_agents(scenario, rows);
    states.copy_from_slice(&next);
}

/// The paper's quadratic cost of one agent (weights, goal, `u_ref`; no obstacles added): the
/// trajectory-cost metric, and the base of the agents' planning cost.
pub(crate) fn paper_cost<const NX: usize, const NU: usize, const NO: usize>(
    scenario: &Scenario,
    goal: &[f64],
) -> TrackingCost<f32, NX, NU, NO> {
    let mut cost = TrackingCost::new(
        arr(&scenario.q),
        arr(&scenario.qf),
        arr(&scenario.r),
        arr(goal),
    );
    cost.u_ref = arr(&scenario.u_ref);
    cost
}

/// The scenario's interaction terms in the core's type.
fn interaction(scenario: &Scenario) -> Interaction<f32> {
    let i = scenario.interaction;
    Interaction {
        proximity: i.proximity as f32,
        rotation: i.rotation as f32,
        band: i.band as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::size_of;

    #[test]
    fn an_agent_at_the_host_capacities_is_a_small_part_of_a_megabyte() {
        // The core of each agent (H = 30, M = 1024, 8 neighbours, 16 obstacle slots) and its
        // replay guard: what every agent costs apart from the radio's share.
        let sizes = [
            size_of::<SwarmAgent<Unicycle, 3, 2>>(),
            size_of::<SwarmAgent<Dubins, 4, 2>>(),
            size_of::<SwarmAgent<Quadcopter<f32>, 12, 4>>(),
            size_of::<ReplayGuard<GUARD_SENDERS>>(),
        ];
        eprintln!("unicycle, Dubins, quadcopter agent, replay guard: {sizes:?} bytes");
        assert!(sizes.iter().all(|&s| s < 128 * 1024), "{sizes:?}");
    }
}
