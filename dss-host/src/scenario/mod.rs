//! Scenario files (TOML): robots, starts, goals, obstacles, weights, search and radio settings.
//!
//! Every number of a run is in its file. An unknown key, a wrong type or a bad value is an error
//! that names the file, the key and the line. See `scenarios/*.toml` and the README for the
//! layouts.
//!
//! The file's serde layout is `schema`, its checks `validation`, the line and key of a TOML
//! reading error `diagnostics`, keys overridden on the command line `overrides`, the built-in
//! scenarios `presets`.

mod diagnostics;
mod overrides;
mod presets;
mod schema;
mod validation;

pub use diagnostics::ScenarioError;
pub use overrides::Override;
pub use presets::{QUICK_DEFAULT, QUICK_FORMATION};

use crate::config::RadioConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Capacity limits of the simulator (const generics of the agent core).
pub const MAX_NEIGHBOURS: usize = 8;
/// ADMM rounds per tick: an agent sends `1 + rounds * (MAX_NEIGHBOURS + 1)` messages a tick
/// at most, which must stay within the replay guard's jump cap
/// ([`dss_core::replay::MAX_SEQ_JUMP`]) so that a receiver that missed a whole tick of a sender
/// still admits its next frame.
pub const MAX_ROUNDS: usize = (dss_core::replay::MAX_SEQ_JUMP as usize - 1) / (MAX_NEIGHBOURS + 1);
/// Horizon capacity.
pub const MAX_HORIZON: usize = 30;
/// Sample capacity.
pub const MAX_SAMPLES: usize = 1024;
/// Obstacle capacity.
pub const MAX_OBSTACLES: usize = 16;
/// Agent capacity of the centralised mode.
pub const MAX_AGENTS_CENTRALIZED: usize = 64;

pub use dss_core::{ShapeKind, System};

/// Distributed (DSS) or centralised (one SS over every agent's controls).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// ADMM consensus between neighbours.
    Distributed,
    /// One search over the joint control.
    Centralized,
}

impl Mode {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Distributed => "distributed",
            Mode::Centralized => "centralized",
        }
    }
}

/// What solves each MPC tick (key `search.solver`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Solver {
    /// Stochastic search with the shape function `search.optimizer` (the method).
    #[default]
    Ss,
    /// The IPOPT baseline (feature `ipopt`, docs/ipopt.md), with the `[ipopt]` settings.
    Ipopt,
}

/// The IPOPT baseline's settings (table `[ipopt]`, docs/ipopt.md).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IpoptSpec {
    /// Wall time per tick in seconds (key `time_limit`, default none): past it the solve
    /// stops, the agents hold their plans, and the run reads "time limit".
    pub time_limit: Option<f64>,
    /// IPOPT iterations per tick (key `max_iterations`, default 200).
    pub max_iterations: u32,
}

impl Default for IpoptSpec {
    fn default() -> Self {
        IpoptSpec {
            time_limit: None,
            max_iterations: 200,
        }
    }
}

/// What goes wrong with an agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultKind {
    /// The controller stops for good: the robot brakes to a standstill where it is and never
    /// transmits again.
    Crash,
    /// The controller restarts: the robot stands still and silent for `down_ticks`, then its
    /// agent core starts afresh (no plan, no neighbours, no copies) and rejoins.
    Reboot,
}

/// An agent fault at a tick (distributed mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Fault {
    /// Agent index.
    pub agent: usize,
    /// Crash or reboot.
    pub kind: FaultKind,
    /// Tick at which it happens (the agent does not run in it).
    pub tick: u32,
    /// Ticks a reboot keeps the agent down (0 for a crash).
    pub down_ticks: u32,
}

/// One robot's start and goal (full state vectors).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AgentSpec {
    /// Start state.
    pub start: Vec<f64>,
    /// Goal state.
    pub goal: Vec<f64>,
}

/// A static obstacle: a disc, or a vertical cylinder when `z` is given.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObstacleSpec {
    /// Centre `[x, y]`.
    pub center: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// `[z_min, z_max]` for a cylinder.
    pub z: Option<[f64; 2]>,
}

impl ObstacleSpec {
    /// As the core's obstacle, in f64 (the metrics' and the checks' precision).
    pub fn obstacle(&self) -> dss_core::Obstacle<f64> {
        match self.z {
            None => dss_core::Obstacle::Circle {
                center: self.center,
                radius: self.radius,
            },
            Some([z_min, z_max]) => dss_core::Obstacle::Cylinder {
                center: self.center,
                radius: self.radius,
                z_min,
                z_max,
            },
        }
    }
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// Robot model.
    pub system: System,
    /// Control ticks.
    pub ticks: u32,
    /// Time step (s).
    pub dt: f64,
    /// Horizon (steps).
    pub horizon: usize,
    /// Samples per SS iteration.
    pub samples: usize,
    /// Agent radius (m).
    pub agent_radius: f64,
    /// Arrival tolerance on the position (m).
    pub goal_tolerance: f64,
    /// Neighbourhood radius (m).
    pub neighbour_radius: f64,
    /// Most neighbours per agent.
    pub max_neighbours: usize,
    /// Planner clearance between agents (m).
    pub safety_margin: f64,
    /// State weights.
    pub q: Vec<f64>,
    /// Terminal state weights.
    pub qf: Vec<f64>,
    /// Control weights.
    pub r: Vec<f64>,
    /// Reference control (default zero, hover thrust for quadcopters if given).
    pub u_ref: Vec<f64>,
    /// Shape function.
    pub optimizer: ShapeKind,
    /// What solves each tick (`search.solver`, default stochastic search).
    pub solver: Solver,
    /// The IPOPT baseline's settings (`[ipopt]`).
    pub ipopt: IpoptSpec,
    /// Sampling std.
    pub sigma: Vec<f64>,
    /// SS iterations per ADMM round.
    pub ss_iterations: usize,
    /// ADMM rounds per tick, per optimizer.
    pub admm_rounds: PerOptimizer<usize>,
    /// State penalty, per optimizer.
    pub rho: PerOptimizer<f64>,
    /// Control penalty.
    pub mu: PerOptimizer<f64>,
    /// MPPI temperature.
    pub mppi_eta: f64,
    /// MPPI's temperature set per iteration by an effective sample size, as a fraction of the
    /// samples (`dss_core::Shape::MppiEss`; default none: the fixed `mppi_eta`, the paper).
    pub mppi_ess: Option<f64>,
    /// Elite fraction (Tsallis, CEM).
    pub elite: f64,
    /// Tsallis q.
    pub tsallis_q: f64,
    /// Centralised SS iterations per tick, per optimizer.
    pub centralized_iterations: PerOptimizer<usize>,
    /// Control bounds.
    pub lower: Vec<f64>,
    /// Control bounds.
    pub upper: Vec<f64>,
    /// Robots.
    pub agents: Vec<AgentSpec>,
    /// Obstacles.
    pub obstacles: Vec<ObstacleSpec>,
    /// Radio model.
    pub radio: RadioConfig,
    /// Quantised messages.
    pub quantised: bool,
    /// Ticks a silent former neighbour stays an obstacle (`dss_core::AgentConfig::silent_hold`).
    pub silent_hold: u32,
    /// Control ticks per planning step: the planner's Euler step is `plan_dt = dt *
    /// ticks_per_step` (key `plan_dt`, default `dt`), its horizon `horizon * plan_dt` seconds.
    pub ticks_per_step: u32,
    /// Soft interaction terms (key `[interaction]`, default off: the paper's cost).
    pub interaction: InteractionSpec,
    /// Neighbours by predicted closest approach under this many metres
    /// (`dss_core::Selection::Approach`; default none: the `max_neighbours` nearest, the paper).
    pub approach_radius: Option<f64>,
    /// Plans also keep clear of the neighbours' announced globals
    /// (`dss_core::AgentConfig::avoid_globals`; default false, the paper).
    pub avoid_globals: bool,
    /// Pairs within the planning reach count as colliding only while closing in
    /// (`dss_core::AgentConfig::escape_contacts`; default false, the paper).
    pub escape_contacts: bool,
    /// Agent faults, in file order.
    pub faults: Vec<Fault>,
    /// The method as published ([`Scenario::as_published`], `--paper`) in place of the
    /// file's method keys.
    pub paper: bool,
    /// Whether the file's method keys were set before [`Scenario::as_published`] reset them.
    pub paper_reset_method: bool,
    /// The file's TOML document with the overrides applied: the scenario as it runs, in the
    /// file's layout (`resolved_scenario` of `results.json`).
    #[serde(skip)]
    pub document: toml::Table,
}

/// A search setting per optimizer (the file gives one number for all, or a table
/// `{ tsallis = .., cem = .., mppi = .. }`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PerOptimizer<T> {
    /// With Tsallis MPPI.
    pub tsallis: T,
    /// With CEM.
    pub cem: T,
    /// With MPPI.
    pub mppi: T,
}

impl<T: Copy> PerOptimizer<T> {
    /// The same value for every optimizer.
    pub const fn all(v: T) -> Self {
        Self {
            tsallis: v,
            cem: v,
            mppi: v,
        }
    }

    /// The value for `optimizer`.
    pub fn get(&self, optimizer: ShapeKind) -> T {
        match optimizer {
            ShapeKind::Tsallis => self.tsallis,
            ShapeKind::Cem | ShapeKind::CemSoft => self.cem,
            ShapeKind::Mppi => self.mppi,
        }
    }
}

/// Run settings that are not in the scenario file.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    /// Distributed or centralised.
    pub mode: Mode,
    /// Shape function (overrides the scenario's).
    pub optimizer: ShapeKind,
    /// Noise and radio seed.
    pub seed: u64,
    /// Worker threads (1 or more).
    pub threads: usize,
}

impl RunOptions {
    /// A run of `scenario` in `mode` with its own optimizer, seed `seed`, on 2 threads (a run
    /// is the same whatever the thread count).
    pub fn of(scenario: &Scenario, mode: Mode, seed: u64) -> Self {
        RunOptions {
            mode,
            optimizer: scenario.optimizer,
            seed,
            threads: 2,
        }
    }
}

/// The position of a state of `system` (its position components; `z = 0` for planar robots).
pub fn goal_position(scenario: &Scenario, goal: &[f64]) -> [f64; 3] {
    match scenario.system {
        System::Unicycle | System::Dubins => [goal[0], goal[1], 0.0],
        System::Quadcopter => [goal[0], goal[1], goal[2]],
    }
}

/// The soft interaction terms (`dss_core::Interaction`): weights per step and range in metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct InteractionSpec {
    /// Proximity weight.
    pub proximity: f64,
    /// Clockwise-passing weight.
    pub rotation: f64,
    /// Range in metres.
    pub band: f64,
}

impl Scenario {
    /// The method as published: planning at the control period, no interaction terms, no
    /// check against announced globals, every contact counted.
    pub fn as_published(&mut self) {
        self.paper_reset_method |= self.method_on();
        self.ticks_per_step = 1;
        self.interaction = InteractionSpec::default();
        self.approach_radius = None;
        self.avoid_globals = false;
        self.escape_contacts = false;
        self.mppi_ess = None;
        self.paper = true;
    }

    /// Whether the scenario as written differs from the method as published: it sets one of
    /// the method keys (`plan_dt`, `[interaction]`, `approach_radius`, `avoid_globals`,
    /// `escape_contacts`, `search.mppi_ess`). If not,
    /// the paper and the method presets are the same run.
    pub fn has_method_keys(&self) -> bool {
        self.paper_reset_method || self.method_on()
    }

    /// Whether method keys are in effect (the scenario is not the method as published).
    pub fn method_on(&self) -> bool {
        self.ticks_per_step != 1
            || self.interaction != InteractionSpec::default()
            || self.approach_radius.is_some()
            || self.avoid_globals
            || self.escape_contacts
            || self.mppi_ess.is_some()
    }

    /// The optimizer's name in outputs: `ipopt` for the IPOPT baseline, else the shape's.
    pub fn optimizer_name(&self) -> &'static str {
        match self.solver {
            Solver::Ss => self.optimizer.name(),
            Solver::Ipopt => "ipopt",
        }
    }

    /// The planner's Euler step in seconds: `dt * ticks_per_step`.
    pub fn plan_dt(&self) -> f64 {
        self.dt * self.ticks_per_step as f64
    }

    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with(path, &[])
    }

    /// Reads a scenario file, applies `overrides` and validates it ([`Override`]).
    pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: name.clone(),
            line: None,
            key: String::new(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse_with(&name, &src, overrides)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(file: &str, src: &str) -> Result<Self, ScenarioError> {
        validation::validate(file, src)
    }

    /// Parses scenario text, applies `overrides` and validates it; `file` names it in errors.
    pub fn parse_with(
        file: &str,
        src: &str,
        overrides: &[Override],
    ) -> Result<Self, ScenarioError> {
        overrides::parse_with(file, src, overrides)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Attack;

    fn with(replace: &str, by: &str) -> Result<Scenario, ScenarioError> {
        assert!(QUICK_DEFAULT.contains(replace), "{replace}");
        Scenario::parse("t.toml", &QUICK_DEFAULT.replacen(replace, by, 1))
    }

    #[test]
    fn the_built_in_default_is_valid() {
        let s = Scenario::quick_default();
        assert_eq!(s.agents.len(), 4);
    }

    #[test]
    fn errors_name_file_key_and_line() {
        let line_of = |needle: &str| {
            QUICK_DEFAULT
                .lines()
                .position(|l| l.starts_with(needle))
                .unwrap()
                + 1
        };
        let e = with("samples = ", "samples = -").unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.line),
            ("samples", Some(line_of("samples = ")))
        );
        assert!(e.to_string().starts_with("t.toml:"), "{e}");
        let e = with("dt = ", "dt = nan #").unwrap_err();
        assert_eq!(e.key, "dt");
        let e = with("ticks = ", "tickz = ").unwrap_err();
        assert!(
            e.message.contains("unknown key") || e.message.contains("missing"),
            "{e}"
        );
        assert!(e.line.is_some(), "{e}");
        let e = with("ticks = ", "ticks = \"many\" #").unwrap_err();
        assert_eq!(e.line, Some(line_of("ticks = ")), "{e}");
        let e = with("sigma = [", "sigma = [-1.0, ").unwrap_err();
        assert_eq!(e.key, "search.sigma");
        let e = with("elite = ", "elite = 1.5 #").unwrap_err();
        assert_eq!(e.key, "search.elite");
    }

    #[test]
    fn search_settings_per_optimizer() {
        let base = Scenario::quick_default();
        assert_eq!(base.admm_rounds, PerOptimizer::all(10));
        assert_eq!(base.mu, base.rho);
        let s = with(
            "admm_rounds = 10\nrho = 0.2\n",
            "admm_rounds = { tsallis = 40, cem = 40, mppi = 50 }\nrho = { tsallis = 0.85, cem = 1, mppi = 1.5 }\n",
        )
        .unwrap();
        assert_eq!(s.admm_rounds.get(ShapeKind::Tsallis), 40);
        assert_eq!(s.admm_rounds.get(ShapeKind::Mppi), 50);
        assert_eq!(s.rho.get(ShapeKind::Tsallis), 0.85);
        assert_eq!(s.rho.get(ShapeKind::Cem), 1.0);
        assert_eq!(s.rho.get(ShapeKind::Mppi), 1.5);
        // Without `mu`, the control penalty follows rho per optimizer.
        assert_eq!(s.mu, s.rho);
        let s = with(
            "centralized_iterations = { tsallis = 50, cem = 50, mppi = 80 }",
            "centralized_iterations = 7",
        )
        .unwrap();
        assert_eq!(s.centralized_iterations, PerOptimizer::all(7));
    }

    #[test]
    fn radio_security_options() {
        let base = Scenario::quick_default();
        assert!(!base.radio.auth && base.radio.attack.is_none());
        let text = format!(
            "{QUICK_DEFAULT}\n[radio]\nauth = true\nkey = \"{}\"\nattack = {{ forged = 2, replayed = 3 }}\n",
            "0f".repeat(32)
        );
        let s = Scenario::parse("t.toml", &text).unwrap();
        assert!(s.radio.auth);
        assert_eq!(s.radio.key, [0x0f; 32]);
        assert_eq!(
            s.radio.attack,
            Some(Attack {
                forged: 2,
                replayed: 3
            })
        );
        let bad = format!(
            "{QUICK_DEFAULT}\n[radio]\nauth = true\nkey = \"+f{}\"\n",
            "0".repeat(62)
        );
        let e = Scenario::parse("t.toml", &bad).unwrap_err();
        assert_eq!(e.key, "radio.key");
        assert!(e.line.is_some(), "{e}");
    }
}
