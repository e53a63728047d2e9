//! Validation: every value of the file checked against its range and its shape (vector
//! lengths from the system's dimensions, capacities of the agent core), in file order, the
//! first bad one reported with its key and line.

use super::diagnostics::{line_at, toml_error, ScenarioError};
use super::schema::{
    AgentFile, BoundsFile, ByOptimizer, CostFile, FaultFile, File, InteractionFile, IpoptFile,
    ObstacleFile, RadioFile, SearchFile,
};
use super::{
    goal_position, AgentSpec, Fault, FaultKind, InteractionSpec, IpoptSpec, ObstacleSpec,
    PerOptimizer, Scenario, Solver, MAX_HORIZON, MAX_NEIGHBOURS, MAX_OBSTACLES, MAX_ROUNDS,
    MAX_SAMPLES,
};
use crate::config::{Attack, CorruptionMode, GilbertElliott, RadioConfig, MSG_CAPACITY};
use dss_core::msg::{
    encode, fragment_count, max_encoded_len, Body, Header, Message, Values, AUTH_LEN,
    FRAGMENT_HEADER_LEN, MAX_FRAGMENTS,
};
use std::ops::Range;
use toml::Spanned;

/// The largest magnitude of a start or goal component (metres, radians, metres per second):
/// the stage cost of a distance of twice this, summed over a horizon, stays far inside f32.
const MAX_STATE: f64 = 1e4;

/// The most agents a scenario may hold: `scripts/memory.sh` measured 0.33 MB of resident
/// memory per agent at 2,000 agents, growing with the swarm (each receiver keeps state per
/// fragment in flight), so 10,000 agents take several GB.
const MAX_AGENTS: usize = 10_000;

/// Parses and validates scenario text; `file` names it in errors.
pub(super) fn validate(file: &str, src: &str) -> Result<Scenario, ScenarioError> {
    let c = Checker { file, src };
    let raw: File = toml::from_str(src).map_err(|e| toml_error(file, src, &e))?;
    let (nx, nu) = raw.system.dims();
    let ticks = c.count("ticks", &raw.ticks, 1, 1_000_000)? as u32;
    let dt = c.number("dt", &raw.dt, 0.0, 10.0, true)?;
    let horizon = c.count("horizon", &raw.horizon, 1, MAX_HORIZON as i64)?;
    let samples = c.count("samples", &raw.samples, 1, MAX_SAMPLES as i64)?;
    let agent_radius = c.number("agent_radius", &raw.agent_radius, 0.0, 100.0, false)?;
    let goal_tolerance = c.number("goal_tolerance", &raw.goal_tolerance, 0.0, 100.0, true)?;
    let neighbour_radius = c.number("neighbour_radius", &raw.neighbour_radius, 0.0, 1e6, false)?;
    let max_neighbours = c.count(
        "max_neighbours",
        &raw.max_neighbours,
        0,
        MAX_NEIGHBOURS as i64,
    )?;
    let safety_margin = c.number("safety_margin", &raw.safety_margin, 0.0, 100.0, false)?;
    let cost = c.cost(&raw.cost, nx, nu)?;
    let search = c.search(&raw.search, nu)?;
    let (lower, upper) = c.bounds(&raw.bounds, nu)?;
    let agents = c.agents(&raw.agents, nx)?;
    let obstacles = c.obstacles(&raw.obstacles)?;
    let radio = c.radio(&raw.radio)?;
    c.fragments(&raw.radio, &radio, nx, nu, horizon)?;
    let silent_hold = match &raw.silent_hold {
        Some(v) => c.count("silent_hold", v, 0, u32::MAX as i64)? as u32,
        None => 500,
    };
    let faults = c.faults(&raw.faults, agents.len(), ticks)?;
    let ticks_per_step = c.ticks_per_step(&raw.plan_dt, dt)?;
    let approach_radius = match &raw.approach_radius {
        Some(v) => Some(c.number("approach_radius", v, 0.0, 1e6, true)?),
        None => None,
    };
    let interaction = c.interaction(&raw.interaction)?;
    let ipopt = c.ipopt(&raw.ipopt)?;
    if raw.search.solver == Solver::Ipopt && !cfg!(feature = "ipopt") {
        return Err(c.err(
            "search.solver",
            0..0,
            "ipopt needs dss-host built with the feature ipopt (cargo build --features ipopt, docs/ipopt.md)",
        ));
    }
    let scenario = Scenario {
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
        q: cost.q,
        qf: cost.qf,
        r: cost.r,
        u_ref: cost.u_ref,
        optimizer: raw.search.optimizer,
        solver: raw.search.solver,
        ipopt,
        sigma: search.sigma,
        ss_iterations: search.ss_iterations,
        admm_rounds: search.admm_rounds,
        rho: search.rho,
        mu: search.mu,
        mppi_eta: search.mppi_eta,
        mppi_ess: search.mppi_ess,
        elite: search.elite,
        tsallis_q: search.tsallis_q,
        centralized_iterations: search.centralized_iterations,
        lower,
        upper,
        agents,
        obstacles,
        radio,
        quantised: raw.radio.quantised.unwrap_or(false),
        silent_hold,
        faults,
        ticks_per_step,
        interaction,
        approach_radius,
        avoid_globals: raw.avoid_globals,
        escape_contacts: raw.escape_contacts,
        paper: false,
        paper_reset_method: false,
        document: toml::from_str(src).unwrap_or_default(),
    };
    c.starts_clear(&raw.agents, &scenario)?;
    c.starts_apart(&raw.agents, &scenario)?;
    Ok(scenario)
}

/// The checked `[cost]` table.
struct Cost {
    q: Vec<f64>,
    qf: Vec<f64>,
    r: Vec<f64>,
    u_ref: Vec<f64>,
}

/// The checked `[search]` table.
struct Search {
    sigma: Vec<f64>,
    ss_iterations: usize,
    admm_rounds: PerOptimizer<usize>,
    rho: PerOptimizer<f64>,
    mu: PerOptimizer<f64>,
    mppi_eta: f64,
    mppi_ess: Option<f64>,
    elite: f64,
    tsallis_q: f64,
    centralized_iterations: PerOptimizer<usize>,
}

pub(super) struct Checker<'a> {
    pub(super) file: &'a str,
    pub(super) src: &'a str,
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

    fn cost(&self, f: &CostFile, nx: usize, nu: usize) -> Result<Cost, ScenarioError> {
        Ok(Cost {
            q: self.vector("cost.q", &f.q, nx, true)?,
            qf: self.vector("cost.qf", &f.qf, nx, true)?,
            r: self.vector("cost.r", &f.r, nu, true)?,
            u_ref: match &f.u_ref {
                Some(v) => self.vector("cost.u_ref", v, nu, false)?,
                None => vec![0.0; nu],
            },
        })
    }

    /// The checked `[ipopt]` table (its defaults if there is none).
    fn ipopt(&self, f: &Option<IpoptFile>) -> Result<IpoptSpec, ScenarioError> {
        let mut spec = IpoptSpec::default();
        if let Some(f) = f {
            if let Some(t) = &f.time_limit {
                spec.time_limit = Some(self.number("ipopt.time_limit", t, 0.0, 86_400.0, true)?);
            }
            if let Some(n) = &f.max_iterations {
                spec.max_iterations = self.count("ipopt.max_iterations", n, 1, 100_000)? as u32;
            }
        }
        Ok(spec)
    }

    fn search(&self, s: &SearchFile, nu: usize) -> Result<Search, ScenarioError> {
        let sigma = self.vector("search.sigma", &s.sigma, nu, true)?;
        if let Some(z) = sigma.iter().find(|v| **v <= 0.0) {
            return Err(self.err("search.sigma", s.sigma.span(), format!("{z} is not > 0")));
        }
        let ss_iterations = self.count("search.ss_iterations", &s.ss_iterations, 1, 10_000)?;
        let admm_rounds = self.per_optimizer("search.admm_rounds", &s.admm_rounds, |k, v| {
            self.count(k, v, 1, MAX_ROUNDS as i64)
        })?;
        let rho = self.per_optimizer("search.rho", &s.rho, |k, v| {
            self.number(k, v, 0.0, 1e6, false)
        })?;
        let mu = match &s.mu {
            Some(m) => PerOptimizer::all(self.number("search.mu", m, 0.0, 1e6, false)?),
            None => rho,
        };
        let mppi_eta = self.number("search.mppi_eta", &s.mppi_eta, 0.0, 1e12, true)?;
        let mppi_ess = match &s.mppi_ess {
            Some(e) => Some(self.number("search.mppi_ess", e, 0.0, 1.0, true)?),
            None => None,
        };
        let elite = self.number("search.elite", &s.elite, 0.0, 1.0, true)?;
        let tsallis_q = self.number("search.tsallis_q", &s.tsallis_q, -1e6, 0.999_999, false)?;
        let centralized_iterations = self.per_optimizer(
            "search.centralized_iterations",
            &s.centralized_iterations,
            |k, v| self.count(k, v, 1, 10_000),
        )?;
        Ok(Search {
            sigma,
            ss_iterations,
            admm_rounds,
            rho,
            mu,
            mppi_eta,
            mppi_ess,
            elite,
            tsallis_q,
            centralized_iterations,
        })
    }

    fn bounds(&self, b: &BoundsFile, nu: usize) -> Result<(Vec<f64>, Vec<f64>), ScenarioError> {
        let lower = self.vector("bounds.lower", &b.lower, nu, false)?;
        let upper = self.vector("bounds.upper", &b.upper, nu, false)?;
        if lower.iter().zip(&upper).any(|(l, u)| l > u) {
            return Err(self.err(
                "bounds.lower",
                b.lower.span(),
                "a lower bound exceeds its upper bound",
            ));
        }
        Ok((lower, upper))
    }

    fn agents(&self, agents: &[AgentFile], nx: usize) -> Result<Vec<AgentSpec>, ScenarioError> {
        if agents.is_empty() {
            return Err(self.err("agents", 0..0, "at least one agent is needed"));
        }
        if agents.len() > MAX_AGENTS {
            return Err(self.err(
                "agents",
                0..0,
                format!(
                    "{} agents, at most {MAX_AGENTS} (0.17-0.33 MB of memory each at 500-2,000 \
                     agents, more in larger swarms: scripts/memory.sh)",
                    agents.len()
                ),
            ));
        }
        let mut out = Vec::new();
        for (i, a) in agents.iter().enumerate() {
            out.push(AgentSpec {
                start: self.state(&format!("agents[{i}].start"), &a.start, nx)?,
                goal: self.state(&format!("agents[{i}].goal"), &a.goal, nx)?,
            });
        }
        Ok(out)
    }

    /// No agent starts inside an obstacle (radius included): it would be in collision before
    /// the first tick and could not plan its way out cleanly.
    fn starts_clear(&self, files: &[AgentFile], scn: &Scenario) -> Result<(), ScenarioError> {
        for (i, (file, a)) in files.iter().zip(&scn.agents).enumerate() {
            let p = goal_position(scn, &a.start);
            for (j, o) in scn.obstacles.iter().enumerate() {
                let gap = crate::clearance::obstacle(&o.obstacle(), &p, &p, scn.agent_radius);
                if gap < 0.0 {
                    return Err(self.err(
                        &format!("agents[{i}].start"),
                        file.start.span(),
                        format!(
                            "inside obstacles[{j}] (the agent's body overlaps it by {:.3} m)",
                            -gap
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// No two agents start closer than one agent radius (a centre inside another's body):
    /// their bodies would be one, with no direction to part in. A lighter contact is allowed: it
    /// is a collision in the first step, which `escape_contacts` is for. Sorted by x and swept,
    /// so ten thousand agents take milliseconds.
    fn starts_apart(&self, files: &[AgentFile], scn: &Scenario) -> Result<(), ScenarioError> {
        let r = scn.agent_radius;
        let p: Vec<[f64; 3]> = scn
            .agents
            .iter()
            .map(|a| goal_position(scn, &a.start))
            .collect();
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by(|&a, &b| p[a][0].total_cmp(&p[b][0]).then(a.cmp(&b)));
        for (k, &i) in order.iter().enumerate() {
            for &j in order[k + 1..]
                .iter()
                .take_while(|&&j| p[j][0] - p[i][0] < r)
            {
                let d = (0..3)
                    .map(|c| (p[j][c] - p[i][c]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if d < r {
                    let (first, second) = (i.min(j), i.max(j));
                    return Err(self.err(
                        &format!("agents[{second}].start"),
                        files[second].start.span(),
                        format!(
                            "{d:.3} m from agents[{first}].start, less than agent_radius \
                             ({r} m): one body inside the other"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A start or goal state: `nx` finite numbers within [`MAX_STATE`] (a goal 1e30 m away
    /// would overflow the agents' f32 costs and freeze them).
    fn state(
        &self,
        key: &str,
        v: &Spanned<Vec<f64>>,
        nx: usize,
    ) -> Result<Vec<f64>, ScenarioError> {
        let x = self.vector(key, v, nx, false)?;
        match x.iter().find(|e| e.abs() > MAX_STATE) {
            Some(e) => Err(self.err(
                key,
                v.span(),
                format!(
                    "{e:e} is beyond +-{MAX_STATE:e} (the agents' f32 costs of a distance that \
                     large overflow)"
                ),
            )),
            None => Ok(x),
        }
    }

    fn obstacles(&self, obstacles: &[ObstacleFile]) -> Result<Vec<ObstacleSpec>, ScenarioError> {
        if obstacles.len() > MAX_OBSTACLES {
            return Err(self.err(
                "obstacles",
                0..0,
                format!("at most {MAX_OBSTACLES} obstacles"),
            ));
        }
        let mut out = Vec::new();
        for (i, o) in obstacles.iter().enumerate() {
            let center = self.vector(&format!("obstacles[{i}].center"), &o.center, 2, false)?;
            let radius =
                self.number(&format!("obstacles[{i}].radius"), &o.radius, 0.0, 1e6, true)?;
            let z = match &o.z {
                Some(z) => {
                    let v = self.vector(&format!("obstacles[{i}].z"), z, 2, false)?;
                    if v[0] > v[1] {
                        return Err(self.err(
                            &format!("obstacles[{i}].z"),
                            z.span(),
                            "z_min exceeds z_max",
                        ));
                    }
                    Some([v[0], v[1]])
                }
                None => None,
            };
            out.push(ObstacleSpec {
                center: [center[0], center[1]],
                radius,
                z,
            });
        }
        Ok(out)
    }

    /// Every message fits the fragment header's 255 fragments at the MTU: the largest, a
    /// global of `horizon x (nx + nu)` plain values (authenticated if the radio is), would
    /// otherwise never be sent (a quadcopter at `mtu = 16` needs over 300).
    fn fragments(
        &self,
        rf: &RadioFile,
        radio: &RadioConfig,
        nx: usize,
        nu: usize,
        horizon: usize,
    ) -> Result<(), ScenarioError> {
        let len = largest_frame(nx, nu, horizon, radio.auth);
        if fragment_count(len, radio.mtu).is_ok() {
            return Ok(());
        }
        let least = FRAGMENT_HEADER_LEN + len.div_ceil(MAX_FRAGMENTS);
        let span = rf.mtu.as_ref().map_or(0..0, |v| v.span());
        Err(self.err(
            "radio.mtu",
            span,
            format!(
                "{} is too small: a global message of {len} bytes needs more than \
                 {MAX_FRAGMENTS} fragments (at least mtu = {least})",
                radio.mtu
            ),
        ))
    }

    fn radio(&self, rf: &RadioFile) -> Result<RadioConfig, ScenarioError> {
        let c = self;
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
        radio.corruption_mode = match (&rf.corruption_bits, &rf.corruption_burst) {
            (Some(_), Some(b)) => {
                return Err(c.err(
                    "radio.corruption_burst",
                    b.span(),
                    "give either `corruption_bits` or `corruption_burst`, not both",
                ))
            }
            (Some(k), None) => {
                CorruptionMode::Bits(c.count("radio.corruption_bits", k, 1, 64)? as u32)
            }
            (None, Some(b)) => {
                CorruptionMode::Burst(c.count("radio.corruption_burst", b, 2, 2048)? as u32)
            }
            (None, None) => CorruptionMode::SINGLE_BIT,
        };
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
        Ok(radio)
    }

    /// A setting given once or per optimizer, each value checked by `check` under its key
    /// (`key`, or `key.tsallis` etc. in a table).
    fn per_optimizer<T: Copy, U>(
        &self,
        key: &str,
        v: &Spanned<ByOptimizer<T>>,
        check: impl Fn(&str, &Spanned<T>) -> Result<U, ScenarioError>,
    ) -> Result<PerOptimizer<U>, ScenarioError> {
        Ok(match v.get_ref() {
            ByOptimizer::One(x) => {
                let one = || check(key, &Spanned::new(v.span(), *x));
                PerOptimizer {
                    tsallis: one()?,
                    cem: one()?,
                    mppi: one()?,
                }
            }
            ByOptimizer::Each(e) => PerOptimizer {
                tsallis: check(&format!("{key}.tsallis"), &e.tsallis)?,
                cem: check(&format!("{key}.cem"), &e.cem)?,
                mppi: check(&format!("{key}.mppi"), &e.mppi)?,
            },
        })
    }

    /// Control ticks per planning step from the `plan_dt` key (a whole multiple of `dt`).
    fn ticks_per_step(
        &self,
        plan_dt: &Option<Spanned<f64>>,
        dt: f64,
    ) -> Result<u32, ScenarioError> {
        let Some(v) = plan_dt else {
            return Ok(1);
        };
        let plan_dt = self.number("plan_dt", v, 0.0, 10.0, true)?;
        let k = (plan_dt / dt).round();
        if !(1.0..=1000.0).contains(&k) || (k * dt - plan_dt).abs() > 1e-9 * plan_dt.max(1.0) {
            return Err(self.err(
                "plan_dt",
                v.span(),
                format!("{plan_dt} is not a whole multiple (1 to 1000) of dt = {dt}"),
            ));
        }
        Ok(k as u32)
    }

    /// The checked `[interaction]` table (absent: off).
    fn interaction(&self, i: &Option<InteractionFile>) -> Result<InteractionSpec, ScenarioError> {
        let Some(i) = i else {
            return Ok(InteractionSpec::default());
        };
        Ok(InteractionSpec {
            proximity: self.number("interaction.proximity", &i.proximity, 0.0, 1e9, false)?,
            rotation: self.number("interaction.rotation", &i.rotation, 0.0, 1e9, false)?,
            band: self.number("interaction.band", &i.band, 0.0, 100.0, false)?,
        })
    }

    fn faults(
        &self,
        faults: &[FaultFile],
        agents: usize,
        ticks: u32,
    ) -> Result<Vec<Fault>, ScenarioError> {
        let c = self;
        let mut out: Vec<Fault> = Vec::new();
        for (i, f) in faults.iter().enumerate() {
            let key = |k: &str| format!("faults[{i}].{k}");
            let agent = c.count(&key("agent"), &f.agent, 0, agents as i64 - 1)?;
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
            if out.iter().any(|g| g.agent == agent) {
                return Err(c.err(&key("agent"), f.agent.span(), "at most one fault per agent"));
            }
            out.push(Fault {
                agent,
                kind: f.kind,
                tick,
                down_ticks,
            });
        }
        Ok(out)
    }
}

/// Every number of a scenario goes to the agent core as `f32`: finite there, not only in `f64`.
fn fits_f32(x: f64) -> bool {
    x.is_finite() && (x as f32).is_finite()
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

/// The length of the largest frame an agent sends: a global message of `horizon` steps of `nx`
/// states and `nu` controls, plain values, a header of the longest varints, and the MAC tag when
/// frames are authenticated.
fn largest_frame(nx: usize, nu: usize, horizon: usize, auth: bool) -> usize {
    let block =
        |n: usize| Values::Plain(heapless::Vec::from_slice(&vec![f32::MAX; n]).unwrap_or_default());
    let msg = Message::<MSG_CAPACITY> {
        header: Header::new(u16::MAX, u32::MAX, u16::MAX, u32::MAX),
        body: Body::Global {
            states: block(horizon * nx),
            controls: block(horizon * nu),
        },
    };
    let mut buf = vec![0u8; max_encoded_len(MSG_CAPACITY)];
    let plain = encode(&msg, &mut buf).unwrap_or(buf.len());
    plain + if auth { AUTH_LEN } else { 0 }
}
