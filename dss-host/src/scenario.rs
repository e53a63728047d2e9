//! Scenario files (TOML): robots, starts, goals, obstacles, weights, search and radio settings.
//!
//! Every number of a run is in its file. An unknown key, a wrong type or a bad value is an error
//! that names the file, the key and the line. See `scenarios/*.toml` and the README for the
//! layouts.

use crate::radio::{Attack, GilbertElliott, RadioConfig};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// Capacity limits of the simulator (const generics of the agent core).
pub const MAX_NEIGHBOURS: usize = 8;
/// Horizon capacity.
pub const MAX_HORIZON: usize = 30;
/// Sample capacity.
pub const MAX_SAMPLES: usize = 1024;
/// Obstacle capacity.
pub const MAX_OBSTACLES: usize = 16;
/// Agent capacity of the centralised mode.
pub const MAX_AGENTS_CENTRALIZED: usize = 64;

/// The built-in default: two pairs of unicycles swap ends head-on in two lanes, a disc between.
pub const QUICK_DEFAULT: &str = include_str!("../../scenarios/quick-swap-4.toml");

/// Robot model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// Kinematic unicycle (3 states, 2 controls).
    Unicycle,
    /// Dubins car with speed state (4, 2).
    Dubins,
    /// Sabatino quadcopter (12, 4).
    Quadcopter,
}

impl System {
    /// (states, controls).
    pub fn dims(self) -> (usize, usize) {
        match self {
            System::Unicycle => (3, 2),
            System::Dubins => (4, 2),
            System::Quadcopter => (12, 4),
        }
    }
}

/// Shape function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Optimizer {
    /// MPPI.
    Mppi,
    /// Cross-entropy method (hard elite).
    Cem,
    /// Tsallis MPPI.
    Tsallis,
}

impl Optimizer {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Mppi => "mppi",
            Optimizer::Cem => "cem",
            Optimizer::Tsallis => "tsallis",
        }
    }
}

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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    system: System,
    ticks: Spanned<i64>,
    dt: Spanned<f64>,
    horizon: Spanned<i64>,
    samples: Spanned<i64>,
    agent_radius: Spanned<f64>,
    goal_tolerance: Spanned<f64>,
    neighbour_radius: Spanned<f64>,
    max_neighbours: Spanned<i64>,
    #[serde(default = "default_margin")]
    safety_margin: Spanned<f64>,
    cost: CostFile,
    search: SearchFile,
    bounds: BoundsFile,
    agents: Vec<AgentFile>,
    #[serde(default)]
    obstacles: Vec<ObstacleFile>,
    #[serde(default)]
    radio: RadioFile,
    #[serde(default)]
    silent_hold: Option<Spanned<i64>>,
    #[serde(default)]
    faults: Vec<FaultFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultFile {
    agent: Spanned<i64>,
    kind: FaultKind,
    tick: Spanned<i64>,
    #[serde(default)]
    down_ticks: Option<Spanned<i64>>,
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

fn default_margin() -> Spanned<f64> {
    Spanned::new(0..0, 0.05)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CostFile {
    q: Spanned<Vec<f64>>,
    qf: Spanned<Vec<f64>>,
    r: Spanned<Vec<f64>>,
    #[serde(default)]
    u_ref: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SearchFile {
    optimizer: Optimizer,
    sigma: Spanned<Vec<f64>>,
    ss_iterations: Spanned<i64>,
    admm_rounds: Spanned<i64>,
    rho: Spanned<f64>,
    #[serde(default)]
    mu: Option<Spanned<f64>>,
    mppi_eta: Spanned<f64>,
    elite: Spanned<f64>,
    tsallis_q: Spanned<f64>,
    centralized_iterations: CentralFile,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CentralFile {
    tsallis: Spanned<i64>,
    cem: Spanned<i64>,
    mppi: Spanned<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundsFile {
    lower: Spanned<Vec<f64>>,
    upper: Spanned<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AgentFile {
    start: Spanned<Vec<f64>>,
    goal: Spanned<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    center: Spanned<Vec<f64>>,
    radius: Spanned<f64>,
    #[serde(default)]
    z: Option<Spanned<Vec<f64>>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RadioFile {
    #[serde(default)]
    loss: Option<Spanned<f64>>,
    #[serde(default)]
    burst: Option<BurstFile>,
    #[serde(default)]
    range: Option<Spanned<f64>>,
    #[serde(default)]
    latency: Option<Spanned<i64>>,
    #[serde(default)]
    duplication: Option<Spanned<f64>>,
    #[serde(default)]
    reorder: Option<bool>,
    #[serde(default)]
    corruption: Option<Spanned<f64>>,
    #[serde(default)]
    mtu: Option<Spanned<i64>>,
    #[serde(default)]
    bandwidth: Option<Spanned<i64>>,
    #[serde(default)]
    quantised: Option<bool>,
    #[serde(default)]
    auth: Option<bool>,
    #[serde(default)]
    key: Option<Spanned<String>>,
    #[serde(default)]
    attack: Option<AttackFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AttackFile {
    #[serde(default)]
    forged: Option<Spanned<i64>>,
    #[serde(default)]
    replayed: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BurstFile {
    good_to_bad: Spanned<f64>,
    bad_to_good: Spanned<f64>,
    loss_good: Spanned<f64>,
    loss_bad: Spanned<f64>,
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
    pub optimizer: Optimizer,
    /// Sampling std.
    pub sigma: Vec<f64>,
    /// SS iterations per ADMM round.
    pub ss_iterations: usize,
    /// ADMM rounds per tick.
    pub admm_rounds: usize,
    /// State penalty.
    pub rho: f64,
    /// Control penalty.
    pub mu: f64,
    /// MPPI temperature.
    pub mppi_eta: f64,
    /// Elite fraction (Tsallis, CEM).
    pub elite: f64,
    /// Tsallis q.
    pub tsallis_q: f64,
    /// Centralised SS iterations per tick for [tsallis, cem, mppi].
    pub centralized_iterations: [usize; 3],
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
    /// Agent faults, in file order.
    pub faults: Vec<Fault>,
}

/// A scenario file that cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// File name.
    pub file: String,
    /// Line (1-based), if known.
    pub line: Option<usize>,
    /// Key path.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

struct Checker<'a> {
    file: &'a str,
    src: &'a str,
}

impl Checker<'_> {
    fn err(&self, key: &str, span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        let line = (span.end > 0).then(|| line_at(self.src, span.start));
        ScenarioError {
            file: self.file.to_string(),
            line,
            key: key.to_string(),
            message: message.into(),
        }
    }

    fn count(&self, key: &str, v: &Spanned<i64>, lo: i64, hi: i64) -> Result<usize, ScenarioError> {
        let x = *v.get_ref();
        if x < lo || x > hi {
            return Err(self.err(key, v.span(), format!("{x} is outside {lo}..={hi}")));
        }
        Ok(x as usize)
    }

    fn number(
        &self,
        key: &str,
        v: &Spanned<f64>,
        lo: f64,
        hi: f64,
        open_lo: bool,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        let below = if open_lo { x <= lo } else { x < lo };
        if !fits_f32(x) || below || x > hi {
            let range = if open_lo {
                format!("({lo}, {hi}]")
            } else {
                format!("[{lo}, {hi}]")
            };
            let x = if x.is_finite() && x.abs() >= 1e9 {
                format!("{x:e}")
            } else {
                x.to_string()
            };
            return Err(self.err(
                key,
                v.span(),
                format!("{x} is not a finite number in {range}"),
            ));
        }
        Ok(x)
    }

    fn vector(
        &self,
        key: &str,
        v: &Spanned<Vec<f64>>,
        len: usize,
        non_negative: bool,
    ) -> Result<Vec<f64>, ScenarioError> {
        let x = v.get_ref();
        if x.len() != len {
            return Err(self.err(
                key,
                v.span(),
                format!("needs {len} numbers, has {}", x.len()),
            ));
        }
        for &e in x {
            let why = if !e.is_finite() {
                format!("{e} is not a finite number")
            } else if !fits_f32(e) {
                format!("{e:e} is outside the f32 range of the agents (|x| <= 3.4e38)")
            } else if non_negative && e < 0.0 {
                format!("{e} is negative (must be >= 0)")
            } else {
                continue;
            };
            return Err(self.err(key, v.span(), why));
        }
        Ok(x.clone())
    }
}

/// The 1-based line holding byte `at` of `src` (clamped to the text).
fn line_at(src: &str, at: usize) -> usize {
    let at = at.min(src.len());
    src.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1
}

/// Every number of a scenario goes to the agent core as `f32`: finite there, not only in `f64`.
fn fits_f32(x: f64) -> bool {
    x.is_finite() && (x as f32).is_finite()
}

/// The dotted path of the table a line belongs to: the last `[table]` or `[[array]]` header at
/// or before line `line` (1-based), an array entry numbered `name[i]`, as the checks name keys.
fn table_path(src: &str, line: usize) -> String {
    let mut path = String::new();
    let mut entries: std::collections::HashMap<String, usize> = Default::default();
    for text in src.lines().take(line) {
        let t = text.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let i = entries.entry(name.clone()).or_insert(0);
            path = format!("{name}[{i}]");
            *i += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            path = name.trim().to_string();
        }
    }
    path
}

/// A bare key as written (quotes dropped).
fn bare(key: &str) -> String {
    key.trim().trim_matches('"').trim_matches('\'').to_string()
}

/// The key a TOML error at byte `at` is about: the key of its line (with the key inside an inline
/// table when the error points there), or the table of a header line.
fn key_at(src: &str, at: usize) -> String {
    let mut at = at.min(src.len());
    while !src.is_char_boundary(at) {
        at -= 1;
    }
    let line = line_at(src, at);
    let start = src[..at].rfind('\n').map_or(0, |i| i + 1);
    let text = src[start..].lines().next().unwrap_or("");
    let t = text.trim();
    if t.starts_with('[') {
        return bare(t.trim_start_matches('[').split(']').next().unwrap_or(""));
    }
    let Some((left, right)) = text.split_once('=') else {
        return String::new();
    };
    let mut key = bare(left);
    // Inside an inline table `k = { a = 1, b = 2 }`: the key left of the last `=` before `at`.
    let col = at.saturating_sub(start).min(text.len());
    let before = text.get(..col).unwrap_or(text);
    if before.len() > left.len() + 1 && right.trim_start().starts_with('{') {
        if let Some(eq) = before.rfind('=').filter(|&eq| eq > left.len()) {
            let inner = before[..eq].rsplit(['{', ',']).next().unwrap_or("");
            if !inner.trim().is_empty() {
                key = format!("{key}.{}", bare(inner));
            }
        }
    }
    let table = table_path(src, line);
    if table.is_empty() {
        key
    } else {
        format!("{table}.{key}")
    }
}

/// Rewords a message of the TOML reader in the terms of the file (keys, integers, numbers).
fn reword(message: &str) -> String {
    let mut m = message.trim().replace('\n', "; ");
    for (from, to) in [
        ("expected i64", "expected an integer"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected struct", "expected a table"),
        ("wanted string or table", "invalid type, expected a string"),
        (", expected nothing", ""),
    ] {
        m = m.replace(from, to);
    }
    m
}

/// A TOML reading error (syntax, type, unknown or missing key) as a [`ScenarioError`]: the line
/// it points at and the dotted key.
fn toml_error(file: &str, src: &str, e: &toml::de::Error) -> ScenarioError {
    let message = e.message();
    let span = e.span().unwrap_or(0..0);
    let error = |line: usize, key: String, message: String| ScenarioError {
        file: file.to_string(),
        line: Some(line),
        key,
        message,
    };
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|r| r.split('`').next())
    {
        // The span is the table that lacks the key.
        let has_keys = src.lines().any(|l| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
        if !has_keys {
            return error(
                1,
                field.to_string(),
                "required key is missing: the file is empty".into(),
            );
        }
        let line = line_at(src, span.start);
        let table = table_path(src, line);
        let key = if table.is_empty() {
            field.to_string()
        } else {
            format!("{table}.{field}")
        };
        return error(line, key, "required key is missing".into());
    }
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (field, expected) = rest.split_once("`, ").unwrap_or((rest, ""));
        let field = field.trim_end_matches('`');
        // The key of the line, unless the unknown key sits inside an inline table on it.
        let mut key = key_at(src, span.start);
        if key.rsplit('.').next() != Some(field) {
            key = if key.is_empty() {
                field.to_string()
            } else {
                format!("{key}.{field}")
            };
        }
        return error(
            line_at(src, span.start),
            key,
            format!("unknown key ({})", reword(expected)),
        );
    }
    // A syntax error inside an array or inline table left open on an earlier line (a missing
    // `]` shows only where the next key starts): point at the line that opened it.
    if let Some(open) = unclosed_bracket(src, span.start) {
        let (opened, line) = (line_at(src, open), line_at(src, span.start));
        if opened < line {
            return error(
                opened,
                key_at(src, open),
                format!(
                    "{} (in the array or table opened on this line, not closed before line \
                     {line})",
                    reword(message)
                ),
            );
        }
    }
    error(
        line_at(src, span.start),
        key_at(src, span.start),
        reword(message),
    )
}

/// The byte offset of the outermost `[` or `{` still open at byte `at` (strings and comments
/// skipped), if any.
fn unclosed_bracket(src: &str, at: usize) -> Option<usize> {
    let mut open: Vec<usize> = Vec::new();
    let (mut string, mut comment, mut escape) = (None::<u8>, false, false);
    for (i, &b) in src.as_bytes().iter().enumerate().take(at) {
        if comment {
            comment = b != b'\n';
            continue;
        }
        if let Some(q) = string {
            if escape {
                escape = false;
            } else if b == b'\\' && q == b'"' {
                escape = true;
            } else if b == q || b == b'\n' {
                string = None;
            }
            continue;
        }
        match b {
            b'"' | b'\'' => string = Some(b),
            b'#' => comment = true,
            b'[' | b'{' => open.push(i),
            b']' | b'}' => {
                open.pop();
            }
            _ => {}
        }
    }
    open.first().copied()
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: name.clone(),
            line: None,
            key: String::new(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&name, &src)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn parse(file: &str, src: &str) -> Result<Self, ScenarioError> {
        let c = Checker { file, src };
        let raw: File = toml::from_str(src).map_err(|e| toml_error(file, src, &e))?;
        let (nx, nu) = raw.system.dims();
        let ticks = c.count("ticks", &raw.ticks, 1, 1_000_000)? as u32;
        let dt = c.number("dt", &raw.dt, 0.0, 10.0, true)?;
        let horizon = c.count("horizon", &raw.horizon, 1, MAX_HORIZON as i64)?;
        let samples = c.count("samples", &raw.samples, 1, MAX_SAMPLES as i64)?;
        let agent_radius = c.number("agent_radius", &raw.agent_radius, 0.0, 100.0, false)?;
        let goal_tolerance = c.number("goal_tolerance", &raw.goal_tolerance, 0.0, 100.0, true)?;
        let neighbour_radius =
            c.number("neighbour_radius", &raw.neighbour_radius, 0.0, 1e6, false)?;
        let max_neighbours = c.count(
            "max_neighbours",
            &raw.max_neighbours,
            0,
            MAX_NEIGHBOURS as i64,
        )?;
        let safety_margin = c.number("safety_margin", &raw.safety_margin, 0.0, 100.0, false)?;
        let q = c.vector("cost.q", &raw.cost.q, nx, true)?;
        let qf = c.vector("cost.qf", &raw.cost.qf, nx, true)?;
        let r = c.vector("cost.r", &raw.cost.r, nu, true)?;
        let u_ref = match &raw.cost.u_ref {
            Some(v) => c.vector("cost.u_ref", v, nu, false)?,
            None => vec![0.0; nu],
        };
        let s = &raw.search;
        let sigma = c.vector("search.sigma", &s.sigma, nu, true)?;
        if let Some(z) = sigma.iter().find(|v| **v <= 0.0) {
            return Err(c.err("search.sigma", s.sigma.span(), format!("{z} is not > 0")));
        }
        let ss_iterations = c.count("search.ss_iterations", &s.ss_iterations, 1, 10_000)?;
        let admm_rounds = c.count("search.admm_rounds", &s.admm_rounds, 1, 10_000)?;
        let rho = c.number("search.rho", &s.rho, 0.0, 1e6, false)?;
        let mu = match &s.mu {
            Some(m) => c.number("search.mu", m, 0.0, 1e6, false)?,
            None => rho,
        };
        let mppi_eta = c.number("search.mppi_eta", &s.mppi_eta, 0.0, 1e12, true)?;
        let elite = c.number("search.elite", &s.elite, 0.0, 1.0, true)?;
        let tsallis_q = c.number("search.tsallis_q", &s.tsallis_q, -1e6, 0.999_999, false)?;
        let ci = &s.centralized_iterations;
        let centralized_iterations = [
            c.count(
                "search.centralized_iterations.tsallis",
                &ci.tsallis,
                1,
                10_000,
            )?,
            c.count("search.centralized_iterations.cem", &ci.cem, 1, 10_000)?,
            c.count("search.centralized_iterations.mppi", &ci.mppi, 1, 10_000)?,
        ];
        let lower = c.vector("bounds.lower", &raw.bounds.lower, nu, false)?;
        let upper = c.vector("bounds.upper", &raw.bounds.upper, nu, false)?;
        if lower.iter().zip(&upper).any(|(l, u)| l > u) {
            return Err(c.err(
                "bounds.lower",
                raw.bounds.lower.span(),
                "a lower bound exceeds its upper bound",
            ));
        }
        if raw.agents.is_empty() {
            return Err(c.err("agents", 0..0, "at least one agent is needed"));
        }
        if raw.agents.len() > u16::MAX as usize {
            return Err(c.err("agents", 0..0, "too many agents"));
        }
        let mut agents = Vec::new();
        for (i, a) in raw.agents.iter().enumerate() {
            agents.push(AgentSpec {
                start: c.vector(&format!("agents[{i}].start"), &a.start, nx, false)?,
                goal: c.vector(&format!("agents[{i}].goal"), &a.goal, nx, false)?,
            });
        }
        if raw.obstacles.len() > MAX_OBSTACLES {
            return Err(c.err(
                "obstacles",
                0..0,
                format!("at most {MAX_OBSTACLES} obstacles"),
            ));
        }
        let mut obstacles = Vec::new();
        for (i, o) in raw.obstacles.iter().enumerate() {
            let center = c.vector(&format!("obstacles[{i}].center"), &o.center, 2, false)?;
            let radius = c.number(&format!("obstacles[{i}].radius"), &o.radius, 0.0, 1e6, true)?;
            let z = match &o.z {
                Some(z) => {
                    let v = c.vector(&format!("obstacles[{i}].z"), z, 2, false)?;
                    if v[0] > v[1] {
                        return Err(c.err(
                            &format!("obstacles[{i}].z"),
                            z.span(),
                            "z_min exceeds z_max",
                        ));
                    }
                    Some([v[0], v[1]])
                }
                None => None,
            };
            obstacles.push(ObstacleSpec {
                center: [center[0], center[1]],
                radius,
                z,
            });
        }
        let rf = &raw.radio;
        let mut radio = RadioConfig::default();
        if let Some(v) = &rf.loss {
            radio.loss = c.number("radio.loss", v, 0.0, 1.0, false)?;
        }
        if let Some(b) = &rf.burst {
            radio.burst = Some(GilbertElliott {
                good_to_bad: c.number("radio.burst.good_to_bad", &b.good_to_bad, 0.0, 1.0, true)?,
                bad_to_good: c.number("radio.burst.bad_to_good", &b.bad_to_good, 0.0, 1.0, true)?,
                loss_good: c.number("radio.burst.loss_good", &b.loss_good, 0.0, 1.0, false)?,
                loss_bad: c.number("radio.burst.loss_bad", &b.loss_bad, 0.0, 1.0, false)?,
            });
        }
        if let Some(v) = &rf.range {
            radio.range = c.number("radio.range", v, 0.0, f64::MAX, true)?;
        }
        if let Some(v) = &rf.latency {
            radio.latency = c.count("radio.latency", v, 0, 100)? as u32;
        }
        if let Some(v) = &rf.duplication {
            radio.duplication = c.number("radio.duplication", v, 0.0, 1.0, false)?;
        }
        radio.reorder = rf.reorder.unwrap_or(false);
        if let Some(v) = &rf.corruption {
            radio.corruption = c.number("radio.corruption", v, 0.0, 1.0, false)?;
        }
        if let Some(v) = &rf.mtu {
            radio.mtu = c.count("radio.mtu", v, 16, 4096)?;
        }
        if let Some(v) = &rf.bandwidth {
            radio.bandwidth = Some(c.count("radio.bandwidth", v, 16, i64::MAX)?);
        }
        radio.auth = rf.auth.unwrap_or(false);
        if let Some(k) = &rf.key {
            radio.key = parse_key(k.get_ref()).ok_or_else(|| {
                c.err(
                    "radio.key",
                    k.span(),
                    "must be 64 hexadecimal digits (32 bytes)",
                )
            })?;
        }
        if let Some(a) = &rf.attack {
            let count = |key: &str, v: &Option<Spanned<i64>>| match v {
                Some(v) => c.count(key, v, 0, 1000),
                None => Ok(0),
            };
            radio.attack = Some(Attack {
                forged: count("radio.attack.forged", &a.forged)?,
                replayed: count("radio.attack.replayed", &a.replayed)?,
            });
        }
        let silent_hold = match &raw.silent_hold {
            Some(v) => c.count("silent_hold", v, 0, u32::MAX as i64)? as u32,
            None => 500,
        };
        let mut faults: Vec<Fault> = Vec::new();
        for (i, f) in raw.faults.iter().enumerate() {
            let key = |k: &str| format!("faults[{i}].{k}");
            let agent = c.count(&key("agent"), &f.agent, 0, agents.len() as i64 - 1)?;
            let tick = c.count(&key("tick"), &f.tick, 0, ticks as i64 - 1)? as u32;
            let down_ticks = match (f.kind, &f.down_ticks) {
                (FaultKind::Reboot, Some(d)) => {
                    c.count(&key("down_ticks"), d, 1, 1_000_000)? as u32
                }
                (FaultKind::Reboot, None) => {
                    return Err(c.err(
                        &key("down_ticks"),
                        f.tick.span(),
                        "a reboot needs down_ticks",
                    ))
                }
                (FaultKind::Crash, Some(d)) => {
                    return Err(c.err(&key("down_ticks"), d.span(), "a crash has no down_ticks"))
                }
                (FaultKind::Crash, None) => 0,
            };
            if faults.iter().any(|g| g.agent == agent) {
                return Err(c.err(&key("agent"), f.agent.span(), "at most one fault per agent"));
            }
            faults.push(Fault {
                agent,
                kind: f.kind,
                tick,
                down_ticks,
            });
        }
        Ok(Scenario {
            name: raw.name,
            description: raw.description,
            system: raw.system,
            ticks,
            dt,
            horizon,
            samples,
            agent_radius,
            goal_tolerance,
            neighbour_radius,
            max_neighbours,
            safety_margin,
            q,
            qf,
            r,
            u_ref,
            optimizer: raw.search.optimizer,
            sigma,
            ss_iterations,
            admm_rounds,
            rho,
            mu,
            mppi_eta,
            elite,
            tsallis_q,
            centralized_iterations,
            lower,
            upper,
            agents,
            obstacles,
            radio,
            quantised: rf.quantised.unwrap_or(false),
            silent_hold,
            faults,
        })
    }

    /// The built-in quick default.
    pub fn quick_default() -> Self {
        Self::parse("scenarios/quick-swap-4.toml (built in)", QUICK_DEFAULT)
            .expect("the built-in scenario is valid")
    }
}

/// 64 hexadecimal digits as 32 bytes.
fn parse_key(hex: &str) -> Option<[u8; 32]> {
    let digits = hex.as_bytes();
    if digits.len() != 64 || !digits.iter().all(u8::is_ascii_hexdigit) {
        return None;
    }
    let mut key = [0u8; 32];
    for (k, pair) in digits.chunks(2).enumerate() {
        let text = std::str::from_utf8(pair).ok()?;
        key[k] = u8::from_str_radix(text, 16).ok()?;
    }
    Some(key)
}

#[cfg(test)]
mod tests {
    use super::*;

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
