//! One MPC tick as a nonlinear program for IPOPT: the controls of one or more agents over the
//! horizon, the paper's quadratic cost of the Euler rollout, control bounds, and collision
//! avoidance as smooth inequalities on squared distances at every step.

use super::model::Model;
use dss_core::ControlBounds;
use ipopt::{BasicProblem, ConstrainedProblem, Index, Number};
use std::cell::RefCell;
use std::time::Instant;

/// IPOPT's infinity (its `nlp_upper_bound_inf` default is 1e19: anything above is no bound).
const INFINITY: f64 = 2e19;

/// A disc obstacle (a cylinder's footprint: the baseline keeps clear of it at every height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Centre `[x, y]` in metres.
    pub center: [f64; 2],
    /// Radius in metres.
    pub radius: f64,
}

/// Another robot's predicted positions, kept clear of but not planned for (a neighbour).
#[derive(Clone, Debug, PartialEq)]
pub struct Predicted {
    /// Its position `[x, y, z]` after each step of the horizon (`positions[t]` after step
    /// `t + 1`); steps past its end hold the last one.
    pub positions: Vec<[f64; 3]>,
    /// Its radius in metres.
    pub radius: f64,
}

/// The paper's cost weights, the same for every agent: `sum_t (x_{t+1} - g)' Q (x_{t+1} - g) +
/// (u_t - u_ref)' R (u_t - u_ref)` plus `(x_H - g)' Qf (x_H - g)`, diagonal (dss-core's
/// `TrackingCost`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights<const NX: usize, const NU: usize> {
    /// Stage state weights.
    pub q: [f64; NX],
    /// Terminal state weights.
    pub qf: [f64; NX],
    /// Control weights.
    pub r: [f64; NU],
    /// The control the cost pulls towards.
    pub u_ref: [f64; NU],
}

/// Whom a program plans and what it pulls them to.
#[derive(Clone, Copy, Debug)]
pub enum Goals<'a, const NX: usize, const NU: usize> {
    /// The centralised program: every planned agent to its goal, each kept clear of the discs,
    /// of every other planned agent and of the predicted robots.
    Joint(&'a [[f64; NX]]),
    /// The ADMM local problem of one agent (dss-core's `LocalProblem`): planned agent 0 is its
    /// own plan, to the goal and clear of the discs, of every copy and of the predicted robots;
    /// planned agents 1.. are its copies of the neighbours' plans, with no cost of their own;
    /// each with its consensus term.
    Local(&'a Local<NX, NU>),
}

/// The consensus side of an ADMM local problem ([`Goals::Local`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Local<const NX: usize, const NU: usize> {
    /// The own goal.
    pub goal: [f64; NX],
    /// The state penalty `rho`.
    pub rho: f64,
    /// The control penalty `mu`.
    pub mu: f64,
    /// Per planned agent (block): the global and duals it is tied to, `None`: no term.
    pub ties: Vec<Option<Tie<NX, NU>>>,
}

/// One block's consensus term `sum_t lam[t]' (x[t+1] - y[t]) + rho/2 |x[t+1] - y[t]|^2 +
/// xi[t]' (u[t] - z[t]) + mu/2 |u[t] - z[t]|^2` (`x[t+1]` the state after step `t`), one entry
/// per step of the horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct Tie<const NX: usize, const NU: usize> {
    /// The global's states `y`.
    pub y: Vec<[f64; NX]>,
    /// The global's controls `z`.
    pub z: Vec<[f64; NU]>,
    /// The state duals `lam`.
    pub lam: Vec<[f64; NX]>,
    /// The control duals `xi`.
    pub xi: Vec<[f64; NU]>,
}

/// What a tick's program is made of besides the agents' states and goals.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings<const NX: usize, const NU: usize> {
    /// Horizon in steps.
    pub horizon: usize,
    /// Planning step in seconds.
    pub dt: f64,
    /// Cost weights.
    pub weights: Weights<NX, NU>,
    /// Control bounds.
    pub bounds: ControlBounds<f64, NU>,
    /// Every agent's radius in metres.
    pub agent_radius: f64,
    /// Extra clearance every distance constraint asks for, in metres.
    pub margin: f64,
    /// Disc obstacles.
    pub discs: Vec<Disc>,
}

/// One distance constraint: agent `agent`'s position after step `step` (1 to H) at least
/// `clearance` from something.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Constraint {
    agent: usize,
    step: usize,
    clearance: f64,
    from: From,
}

/// What a constraint keeps an agent clear of.
#[derive(Clone, Copy, Debug, PartialEq)]
enum From {
    /// A disc, in the plane (`Settings::discs[k]`).
    Disc(usize),
    /// Another planned agent, in 3D.
    Agent(usize),
    /// A predicted robot, in 3D (`Program::predicted[k]`).
    Predicted(usize),
    /// Nothing: the first control, unbounded. A program without distance constraints gets
    /// this one, because the binding builds a slice from IPOPT's constraint multipliers, a null
    /// pointer when there are none (undefined behaviour, caught by Rust's debug checks).
    Free,
}

/// The rollout of one point `u`: states, step Jacobians, and (for the constraint Jacobian)
/// the derivative of every position by every earlier control.
#[derive(Clone, Debug, Default)]
struct Rollout<const NX: usize, const NU: usize> {
    /// The controls it is of.
    u: Vec<f64>,
    /// `x[a][t]`, t = 0..=H.
    x: Vec<Vec<[f64; NX]>>,
    /// `d x[a][t+1] / d x[a][t]`.
    a: Vec<Vec<[[f64; NX]; NX]>>,
    /// `d x[a][t+1] / d u[a][t]`.
    b: Vec<Vec<[[f64; NU]; NX]>>,
    /// `d p(x[a][t]) / d u[a][s]` at `[a][t * H + s]` (s < t), when computed.
    sensitivity: Option<Vec<Vec<[[f64; NU]; 3]>>>,
}

/// The distance constraints of agents at `x0` whose first `avoiding` keep clear, at every
/// step, of the discs, of the other agents and of the `predicted` robots, except those that
/// cannot bind within the horizon (the model's reach keeps them apart); one free constraint if
/// none is left. A local problem's copies avoid nothing themselves (`avoiding = 1`: only the
/// own plan keeps clear).
fn constraints<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    settings: &Settings<NX, NU>,
    x0: &[[f64; NX]],
    predicted: &[Predicted],
    avoiding: usize,
) -> Vec<Constraint> {
    let h = settings.horizon;
    let span = h as f64 * settings.dt;
    let reach: Vec<f64> = x0
        .iter()
        .map(|x| {
            model
                .reach(x, &settings.bounds, span)
                .unwrap_or(f64::INFINITY)
        })
        .collect();
    let p0: Vec<[f64; 3]> = x0.iter().map(M::position).collect();
    let r = settings.agent_radius;
    let mut constraints = Vec::new();
    let mut add = |agent: usize, clearance: f64, from: From| {
        for step in 1..=h {
            constraints.push(Constraint {
                agent,
                step,
                clearance,
                from,
            });
        }
    };
    for a in 0..avoiding {
        for (k, d) in settings.discs.iter().enumerate() {
            let clearance = d.radius + r + settings.margin;
            if planar_distance(&p0[a], &d.center) - reach[a] < clearance {
                add(a, clearance, From::Disc(k));
            }
        }
        for b in a + 1..x0.len() {
            let clearance = 2.0 * r + settings.margin;
            if distance(&p0[a], &p0[b]) - reach[a] - reach[b] < clearance {
                add(a, clearance, From::Agent(b));
            }
        }
        for (k, o) in predicted.iter().enumerate() {
            let clearance = r + o.radius + settings.margin;
            let nearest = o
                .positions
                .iter()
                .map(|q| distance(&p0[a], q))
                .fold(f64::INFINITY, f64::min);
            if nearest - reach[a] < clearance {
                add(a, clearance, From::Predicted(k));
            }
        }
    }
    if constraints.is_empty() {
        constraints.push(Constraint {
            agent: 0,
            step: 1,
            clearance: 0.0,
            from: From::Free,
        });
    }
    constraints
}

/// The program of one tick for IPOPT.
pub struct Program<'a, M, const NX: usize, const NU: usize> {
    model: &'a M,
    settings: &'a Settings<NX, NU>,
    /// Planned agents' states now.
    x0: &'a [[f64; NX]],
    /// Their goals (and, for a local problem, consensus terms).
    goals: Goals<'a, NX, NU>,
    /// Other robots' predicted positions.
    predicted: &'a [Predicted],
    /// The starting point (every agent's plan, `[a][t][j]` flattened).
    start: &'a [f64],
    constraints: Vec<Constraint>,
    jacobian_non_zeros: usize,
    rollout: RefCell<Rollout<NX, NU>>,
    /// Solving stops at its first iteration past this instant (the tick's time limit).
    deadline: Option<Instant>,
    /// Whether it stopped for the deadline.
    pub(super) timed_out: bool,
    /// IPOPT iterations so far.
    iterations: u32,
}

impl<'a, M: Model<NX, NU>, const NX: usize, const NU: usize> Program<'a, M, NX, NU> {
    /// The program of agents at `x0` going to `goals`, keeping clear of the discs, of each other
    /// and of `predicted` (all pairs for [`Goals::Joint`], agent 0's for [`Goals::Local`]), from
    /// the controls `start` (`x0.len() * horizon * NU` of them), stopping after `deadline`. A
    /// constraint that cannot bind within the horizon (the model's reach keeps the pair farther
    /// apart than the clearance) is left out.
    pub fn new(
        model: &'a M,
        settings: &'a Settings<NX, NU>,
        x0: &'a [[f64; NX]],
        goals: Goals<'a, NX, NU>,
        predicted: &'a [Predicted],
        start: &'a [f64],
        deadline: Option<Instant>,
    ) -> Self {
        let (planned, local) = match goals {
            Goals::Joint(g) => (g.len(), false),
            Goals::Local(l) => (l.ties.len(), true),
        };
        assert_eq!(x0.len(), planned, "one goal or tie per agent");
        assert_eq!(
            start.len(),
            x0.len() * settings.horizon * NU,
            "a start per control"
        );
        let avoiding = if local { 1 } else { x0.len() };
        let constraints = constraints(model, settings, x0, predicted, avoiding);
        let jacobian_non_zeros = constraints
            .iter()
            .map(|c| match c.from {
                From::Agent(_) => 2 * c.step * NU,
                From::Free => 1,
                _ => c.step * NU,
            })
            .sum();
        Program {
            model,
            settings,
            x0,
            goals,
            predicted,
            start,
            constraints,
            jacobian_non_zeros,
            rollout: RefCell::new(Rollout::default()),
            deadline,
            timed_out: false,
            iterations: 0,
        }
    }

    /// Distance constraints in the program.
    pub fn constraint_count(&self) -> usize {
        self.constraints
            .iter()
            .filter(|c| c.from != From::Free)
            .count()
    }

    /// IPOPT iterations so far (counted by [`check_deadline`]).
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// The index of control `j` of agent `a` at step `t`.
    fn var(&self, a: usize, t: usize, j: usize) -> usize {
        (a * self.settings.horizon + t) * NU + j
    }

    /// Rolls out `u` (unless it is the point of the last rollout), with the sensitivities if
    /// `sensitivity`.
    fn roll(&self, u: &[f64], sensitivity: bool) {
        let mut r = self.rollout.borrow_mut();
        if r.u != u {
            let h = self.settings.horizon;
            let n = self.x0.len();
            r.u = u.to_vec();
            r.x = vec![Vec::with_capacity(h + 1); n];
            r.a = vec![Vec::with_capacity(h); n];
            r.b = vec![Vec::with_capacity(h); n];
            r.sensitivity = None;
            for a in 0..n {
                let mut x = self.x0[a];
                r.x[a].push(x);
                for t in 0..h {
                    let ut: [f64; NU] = core::array::from_fn(|j| u[self.var(a, t, j)]);
                    let lin = self.model.linearise(&x, &ut, self.settings.dt);
                    x = lin.next;
                    r.x[a].push(x);
                    r.a[a].push(lin.a);
                    r.b[a].push(lin.b);
                }
            }
        }
        if sensitivity && r.sensitivity.is_none() {
            let h = self.settings.horizon;
            let all = (0..self.x0.len())
                .map(|a| {
                    let mut s = vec![[[0.0; NU]; 3]; (h + 1) * h];
                    for from in 0..h {
                        // d x[t] / d u[from] for t = from + 1.., by x[t+1] = A_t x[t].
                        let mut v = r.b[a][from];
                        for t in from + 1..=h {
                            s[t * h + from] = M::POSITION.map(|i| i.map_or([0.0; NU], |i| v[i]));
                            if t < h {
                                v = mat_mul(&r.a[a][t], &v);
                            }
                        }
                    }
                    s
                })
                .collect();
            r.sensitivity = Some(all);
        }
    }
}

/// `a b` for an `NX x NX` and an `NX x NU` matrix.
fn mat_mul<const NX: usize, const NU: usize>(
    a: &[[f64; NX]; NX],
    b: &[[f64; NU]; NX],
) -> [[f64; NU]; NX] {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..NX).map(|k| a[i][k] * b[k][j]).sum()))
}

fn distance(p: &[f64; 3], q: &[f64; 3]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

fn planar_distance(p: &[f64; 3], c: &[f64; 2]) -> f64 {
    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt()
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> Program<'_, M, NX, NU> {
    /// `p - q` for constraint `c` at the rollout `r`: the agent's position less what it keeps
    /// clear of (the plane only for a disc).
    fn offset(&self, c: &Constraint, r: &Rollout<NX, NU>) -> [f64; 3] {
        let p = M::position(&r.x[c.agent][c.step]);
        match c.from {
            From::Disc(k) => {
                let d = &self.settings.discs[k];
                [p[0] - d.center[0], p[1] - d.center[1], 0.0]
            }
            From::Agent(b) => {
                let q = M::position(&r.x[b][c.step]);
                [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
            }
            From::Predicted(k) => {
                let ps = &self.predicted[k].positions;
                let q = ps[(c.step - 1).min(ps.len().saturating_sub(1))];
                [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
            }
            From::Free => [0.0; 3],
        }
    }
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> BasicProblem for Program<'_, M, NX, NU> {
    fn num_variables(&self) -> usize {
        self.start.len()
    }

    fn bounds(&self, lower: &mut [Number], upper: &mut [Number]) -> bool {
        for (k, (l, u)) in lower.iter_mut().zip(upper.iter_mut()).enumerate() {
            *l = self.settings.bounds.lower[k % NU];
            *u = self.settings.bounds.upper[k % NU];
        }
        true
    }

    fn initial_point(&self, x: &mut [Number]) -> bool {
        x.copy_from_slice(self.start);
        true
    }

    fn objective(&self, u: &[Number], obj: &mut Number) -> bool {
        self.roll(u, false);
        let r = self.rollout.borrow();
        let w = &self.settings.weights;
        let h = self.settings.horizon;
        let mut cost = 0.0;
        for a in 0..self.x0.len() {
            let ut = |t: usize| -> [f64; NU] { core::array::from_fn(|j| u[self.var(a, t, j)]) };
            if let Some(goal) = self.goal(a) {
                for t in 0..h {
                    cost += weighted_sq(&w.q, &r.x[a][t + 1], goal);
                    cost += weighted_sq(&w.r, &ut(t), &w.u_ref);
                }
                cost += weighted_sq(&w.qf, &r.x[a][h], goal);
            }
            if let Some((tie, rho, mu)) = self.tie(a) {
                for t in 0..h {
                    cost += tie_term(&r.x[a][t + 1], &tie.y[t], &tie.lam[t], rho);
                    cost += tie_term(&ut(t), &tie.z[t], &tie.xi[t], mu);
                }
            }
        }
        *obj = cost;
        cost.is_finite()
    }

    fn objective_grad(&self, u: &[Number], grad: &mut [Number]) -> bool {
        self.roll(u, false);
        let r = self.rollout.borrow();
        let w = &self.settings.weights;
        let h = self.settings.horizon;
        for a in 0..self.x0.len() {
            let (goal, tie) = (self.goal(a), self.tie(a));
            // d cost / d x[t] of the terms at x[t] itself (t = 1..=H; the terminal's at H).
            let at_state = |t: usize| -> [f64; NX] {
                let x = &r.x[a][t];
                let mut d: [f64; NX] = match goal {
                    Some(g) if t == h => {
                        core::array::from_fn(|k| 2.0 * (w.q[k] + w.qf[k]) * (x[k] - g[k]))
                    }
                    Some(g) => core::array::from_fn(|k| 2.0 * w.q[k] * (x[k] - g[k])),
                    None => [0.0; NX],
                };
                if let Some((tie, rho, _)) = tie {
                    for (k, d) in d.iter_mut().enumerate() {
                        *d += tie.lam[t - 1][k] + rho * (x[k] - tie.y[t - 1][k]);
                    }
                }
                d
            };
            // The adjoint: lambda = d cost / d x[t] through everything after x[t].
            let mut lambda = at_state(h);
            for t in (0..h).rev() {
                let (at, bt) = (&r.a[a][t], &r.b[a][t]);
                for j in 0..NU {
                    let v = self.var(a, t, j);
                    let through: f64 = (0..NX).map(|i| bt[i][j] * lambda[i]).sum();
                    let mut own = match goal {
                        Some(_) => 2.0 * w.r[j] * (u[v] - w.u_ref[j]),
                        None => 0.0,
                    };
                    if let Some((tie, _, mu)) = tie {
                        own += tie.xi[t][j] + mu * (u[v] - tie.z[t][j]);
                    }
                    grad[v] = own + through;
                }
                let stage = match t {
                    0 => [0.0; NX],
                    _ => at_state(t),
                };
                lambda = core::array::from_fn(|k| {
                    stage[k] + (0..NX).map(|i| at[i][k] * lambda[i]).sum::<f64>()
                });
            }
        }
        grad.iter().all(|g| g.is_finite())
    }
}

impl<M, const NX: usize, const NU: usize> Program<'_, M, NX, NU> {
    /// Planned agent `a`'s goal: every agent's in a joint program, agent 0's in a local one.
    fn goal(&self, a: usize) -> Option<&[f64; NX]> {
        match self.goals {
            Goals::Joint(g) => g.get(a),
            Goals::Local(l) => (a == 0).then_some(&l.goal),
        }
    }

    /// Planned agent `a`'s consensus term with `rho` and `mu`, if it has one.
    fn tie(&self, a: usize) -> Option<(&Tie<NX, NU>, f64, f64)> {
        match self.goals {
            Goals::Joint(_) => None,
            Goals::Local(l) => l.ties.get(a)?.as_ref().map(|t| (t, l.rho, l.mu)),
        }
    }
}

/// `lam' (v - y) + penalty/2 |v - y|^2`: one step's consensus term of a state or control.
fn tie_term<const N: usize>(v: &[f64; N], y: &[f64; N], lam: &[f64; N], penalty: f64) -> f64 {
    (0..N)
        .map(|k| {
            let d = v[k] - y[k];
            d * (lam[k] + 0.5 * penalty * d)
        })
        .sum()
}

/// `sum_k w_k (a_k - b_k)^2`.
fn weighted_sq<const N: usize>(w: &[f64; N], a: &[f64; N], b: &[f64; N]) -> f64 {
    (0..N).map(|k| w[k] * (a[k] - b[k]).powi(2)).sum()
}

impl<M: Model<NX, NU>, const NX: usize, const NU: usize> ConstrainedProblem
    for Program<'_, M, NX, NU>
{
    fn num_constraints(&self) -> usize {
        self.constraints.len()
    }

    fn num_constraint_jacobian_non_zeros(&self) -> usize {
        self.jacobian_non_zeros
    }

    fn constraint(&self, u: &[Number], g: &mut [Number]) -> bool {
        self.roll(u, false);
        let r = self.rollout.borrow();
        for (g, c) in g.iter_mut().zip(&self.constraints) {
            *g = match c.from {
                From::Free => u[0],
                _ => {
                    let d = self.offset(c, &r);
                    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
                }
            };
        }
        true
    }

    fn constraint_bounds(&self, lower: &mut [Number], upper: &mut [Number]) -> bool {
        for ((l, u), c) in lower
            .iter_mut()
            .zip(upper.iter_mut())
            .zip(&self.constraints)
        {
            *l = c.clearance * c.clearance;
            *u = INFINITY;
        }
        true
    }

    fn constraint_jacobian_indices(&self, rows: &mut [Index], cols: &mut [Index]) -> bool {
        let mut k = 0;
        for (row, c) in self.constraints.iter().enumerate() {
            if c.from == From::Free {
                rows[k] = row as Index;
                cols[k] = 0;
                k += 1;
                continue;
            }
            let agents = match c.from {
                From::Agent(b) => [Some(c.agent), Some(b)],
                _ => [Some(c.agent), None],
            };
            for a in agents.into_iter().flatten() {
                for s in 0..c.step {
                    for j in 0..NU {
                        rows[k] = row as Index;
                        cols[k] = self.var(a, s, j) as Index;
                        k += 1;
                    }
                }
            }
        }
        true
    }

    fn constraint_jacobian_values(&self, u: &[Number], vals: &mut [Number]) -> bool {
        self.roll(u, true);
        let r = self.rollout.borrow();
        let sens = r.sensitivity.as_ref().expect("computed by roll");
        let h = self.settings.horizon;
        let mut k = 0;
        for c in &self.constraints {
            if c.from == From::Free {
                vals[k] = 1.0;
                k += 1;
                continue;
            }
            let d = self.offset(c, &r);
            let agents = match c.from {
                From::Agent(b) => [Some((c.agent, 2.0)), Some((b, -2.0))],
                _ => [Some((c.agent, 2.0)), None],
            };
            for (a, sign) in agents.into_iter().flatten() {
                for s in 0..c.step {
                    let ds = &sens[a][c.step * h + s];
                    for j in 0..NU {
                        vals[k] = sign * (d[0] * ds[0][j] + d[1] * ds[1][j] + d[2] * ds[2][j]);
                        k += 1;
                    }
                }
            }
        }
        true
    }

    // The Hessian is IPOPT's limited-memory (L-BFGS) approximation ([`super::solve`] sets
    // `hessian_approximation`): IPOPT asks for no exact entries.
    fn num_hessian_non_zeros(&self) -> usize {
        0
    }

    fn hessian_indices(&self, _rows: &mut [Index], _cols: &mut [Index]) -> bool {
        true
    }

    fn hessian_values(
        &self,
        _u: &[Number],
        _obj_factor: Number,
        _lambda: &[Number],
        _vals: &mut [Number],
    ) -> bool {
        false
    }
}

/// IPOPT's per-iteration callback: stops the solve past the deadline.
pub(super) fn check_deadline<M: Model<NX, NU>, const NX: usize, const NU: usize>(
    p: &mut Program<'_, M, NX, NU>,
    data: ipopt::IntermediateCallbackData,
) -> bool {
    p.iterations = data.iter_count.max(0) as u32;
    if p.deadline.is_some_and(|d| Instant::now() >= d) {
        p.timed_out = true;
        return false;
    }
    true
}

/// Test settings of unicycles: `horizon` steps of 0.1 s, the weights `(q, qf, r)` about a
/// zero control, controls within `[-1, 1] x [-2, 2]`, agents of `agent_radius` with a margin of
/// 0.05 m, the `discs`.
#[cfg(test)]
pub(super) fn unicycle_settings(
    horizon: usize,
    (q, qf, r): ([f64; 3], [f64; 3], [f64; 2]),
    agent_radius: f64,
    discs: Vec<Disc>,
) -> Settings<3, 2> {
    Settings {
        horizon,
        dt: 0.1,
        weights: Weights {
            q,
            qf,
            r,
            u_ref: [0.0, 0.0],
        },
        bounds: ControlBounds {
            lower: [-1.0, -2.0],
            upper: [1.0, 2.0],
        },
        agent_radius,
        margin: 0.05,
        discs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dss_core::Unicycle;

    fn settings() -> Settings<3, 2> {
        let disc = Disc {
            center: [0.6, 0.1],
            radius: 0.2,
        };
        let cost = ([1.0, 2.0, 0.1], [5.0, 5.0, 0.5], [0.1, 0.2]);
        unicycle_settings(6, cost, 0.2, vec![disc])
    }

    /// Central differences of `f` at `u`, each variable in turn.
    fn numeric(u: &[f64], f: impl Fn(&[f64]) -> Vec<f64>) -> Vec<Vec<f64>> {
        let h = 1e-6;
        (0..u.len())
            .map(|v| {
                let (mut p, mut m) = (u.to_vec(), u.to_vec());
                p[v] += h;
                m[v] -= h;
                f(&p)
                    .iter()
                    .zip(f(&m))
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect()
            })
            .collect()
    }

    /// Asserts that the objective gradient and the constraint Jacobian of `p` at `u` match
    /// central finite differences.
    fn assert_derivatives<M: Model<3, 2>>(p: &Program<'_, M, 3, 2>, u: &[f64]) {
        let u = u.to_vec();
        let mut grad = vec![0.0; u.len()];
        assert!(p.objective_grad(&u, &mut grad));
        let fd = numeric(&u, |v| {
            let mut o = 0.0;
            p.objective(v, &mut o);
            vec![o]
        });
        for (v, g) in grad.iter().enumerate() {
            assert!(
                (g - fd[v][0]).abs() < 1e-6 * (1.0 + g.abs()),
                "d obj / d u{v}: {g} vs {}",
                fd[v][0]
            );
        }

        let m = p.constraint_count();
        let nnz = p.num_constraint_jacobian_non_zeros();
        let (mut rows, mut cols, mut vals) = (vec![0; nnz], vec![0; nnz], vec![0.0; nnz]);
        p.constraint_jacobian_indices(&mut rows, &mut cols);
        p.constraint_jacobian_values(&u, &mut vals);
        let mut dense = vec![vec![0.0; u.len()]; m];
        for k in 0..nnz {
            dense[rows[k] as usize][cols[k] as usize] += vals[k];
        }
        let fd = numeric(&u, |v| {
            let mut g = vec![0.0; m];
            p.constraint(v, &mut g);
            g
        });
        for row in 0..m {
            for v in 0..u.len() {
                let (exact, approx) = (dense[row][v], fd[v][row]);
                assert!(
                    (exact - approx).abs() < 1e-6 * (1.0 + exact.abs()),
                    "d g{row} / d u{v}: {exact} vs {approx}"
                );
            }
        }
    }

    #[test]
    fn objective_gradient_and_constraint_jacobian_match_finite_differences() {
        let s = settings();
        let x0 = [[0.0, 0.0, 0.3], [1.0, 0.2, 3.0]];
        let goals = [[1.5, 0.0, 0.0], [-0.5, 0.3, 3.1]];
        let predicted = [Predicted {
            positions: (0..6).map(|t| [0.3 + 0.05 * t as f64, 0.4, 0.0]).collect(),
            radius: 0.25,
        }];
        let u: Vec<f64> = (0..2 * 6 * 2)
            .map(|k| 0.4 * ((k * 7 % 11) as f64 / 11.0 - 0.3))
            .collect();
        let p = Program::new(
            &Unicycle,
            &s,
            &x0,
            Goals::Joint(&goals),
            &predicted,
            &u,
            None,
        );
        // Two agents near each other, a disc and a predicted robot: every kind is present.
        assert_eq!(p.constraint_count(), 6 * (2 + 1 + 2));

        assert_derivatives(&p, &u);
    }

    #[test]
    fn the_local_problem_s_gradient_and_jacobian_match_finite_differences() {
        let s = settings();
        // The own plan, a copy tied to its global and a copy with none fresh.
        let x0 = [[0.0, 0.0, 0.3], [1.0, 0.2, 3.0], [0.4, -0.5, 1.2]];
        let tie = |k: f64| Tie {
            y: (0..6)
                .map(|t| [0.1 * t as f64 + k, -0.05 * k, 0.2])
                .collect(),
            z: (0..6).map(|t| [0.3 - 0.02 * t as f64, k]).collect(),
            lam: (0..6).map(|t| [0.2 * k, -0.1, 0.05 * t as f64]).collect(),
            xi: (0..6).map(|t| [0.01 * t as f64, -0.3 * k]).collect(),
        };
        let local = Local {
            goal: [1.5, 0.0, 0.0],
            rho: 0.7,
            mu: 0.3,
            ties: vec![Some(tie(0.5)), None, Some(tie(-0.4))],
        };
        let predicted = [Predicted {
            positions: vec![[0.3, 0.4, 0.0]],
            radius: 0.25,
        }];
        let u: Vec<f64> = (0..3 * 6 * 2)
            .map(|k| 0.4 * ((k * 5 % 13) as f64 / 13.0 - 0.4))
            .collect();
        let goals = Goals::Local(&local);
        let p = Program::new(&Unicycle, &s, &x0, goals, &predicted, &u, None);
        // The own plan's only: the disc, both copies and the predicted robot (all in reach);
        // the copies keep clear of nothing themselves.
        assert_eq!(p.constraint_count(), 6 * (1 + 2 + 1));
        assert!(p.constraints.iter().all(|c| c.agent == 0));
        assert_derivatives(&p, &u);
        // Without ties nor a goal for the copies, their controls do not enter the objective.
        let untied = Local {
            ties: vec![None; 3],
            ..local.clone()
        };
        let p = Program::new(&Unicycle, &s, &x0, Goals::Local(&untied), &[], &u, None);
        let mut grad = vec![0.0; u.len()];
        assert!(p.objective_grad(&u, &mut grad));
        assert!(grad[12..].iter().all(|g| *g == 0.0), "{grad:?}");
        assert!(grad[..12].iter().any(|g| *g != 0.0));
    }

    #[test]
    fn constraints_that_cannot_bind_are_left_out() {
        let mut s = settings();
        s.discs[0].center = [50.0, 0.0];
        let x0 = [[0.0, 0.0, 0.0], [30.0, 0.0, 0.0]];
        let goals = x0;
        let u = vec![0.0; 2 * 6 * 2];
        let p = Program::new(&Unicycle, &s, &x0, Goals::Joint(&goals), &[], &u, None);
        // Reach 6 * 0.1 * 1 m/s = 0.6 m each: neither the disc nor the other agent is in reach
        // (the program holds only the free row).
        assert_eq!(p.constraint_count(), 0);
        assert_eq!(p.num_constraints(), 1);
        s.discs[0].center = [0.9, 0.0];
        let p = Program::new(&Unicycle, &s, &x0, Goals::Joint(&goals), &[], &u, None);
        assert_eq!(p.constraint_count(), 6);
    }
}
