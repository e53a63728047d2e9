//! The augmented Lagrangian of one ADMM round: the local update (stochastic search over the
//! own block and the copies, with collision and consensus terms) and the dual update.

use super::agent::Consensus;
#[cfg(feature = "interaction")]
use super::approach::announced;
use super::config::AgentConfig;
use super::hook::Block;
use super::trajectory::Trajectory;
use crate::cost::{collision_reach, TrackingCost};
use crate::dynamics::Dynamics;
use crate::error::SolveError;
use crate::interaction::contact_lanes;
use crate::noise::NoiseKey;
use crate::scalar::Scalar;
use crate::ss::{LaneScores, Rollout, Solver, SsStatus, LANES};
#[cfg(feature = "interaction")]
use heapless::Vec;

/// The primal residual of a round, over the blocks that have a global: the consensus gap.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residual<S> {
    /// `sqrt(sum over blocks and steps of |x - y|^2)`, in state units (metres for positions).
    pub states: S,
    /// `sqrt(sum over blocks and steps of |u - z|^2)`, in control units.
    pub controls: S,
}

impl<S: Scalar, const NX: usize, const NU: usize, const B: usize, const H: usize>
    Consensus<S, NX, NU, B, H>
{
    /// [`Agent::local_update`](super::Agent::local_update) of the robot `dynamics` and `cost` with
    /// its `solver`.
    pub(super) fn local_update<D: Dynamics<S, NX, NU>, const NO: usize, const M: usize>(
        &mut self,
        dynamics: &D,
        cost: &TrackingCost<S, NX, NU, NO>,
        solver: &mut Solver<S, NU, B, H, M>,
        round: u16,
    ) -> Result<SsStatus<S>, SolveError> {
        self.round = round;
        let key = NoiseKey {
            seed: self.config.seed,
            agent: self.config.id as u32,
            tick: self.tick,
            round: round as u32,
            iteration: 0,
        };
        self.with_problem(dynamics, cost, |problem| solver.solve(problem, key))
    }

    /// Builds the local problem of this round for the robot `dynamics` and `cost` and hands
    /// it to `f`: the one place where the blocks, their globals and duals and the positions to
    /// avoid are gathered, for the stochastic search and for a [`LocalSolver`](super::LocalSolver)
    /// alike.
    #[inline(always)]
    pub(super) fn with_problem<D: Dynamics<S, NX, NU>, const NO: usize, R>(
        &self,
        dynamics: &D,
        cost: &TrackingCost<S, NX, NU, NO>,
        f: impl FnOnce(&LocalProblem<'_, S, D, NX, NU, NO, B, H>) -> R,
    ) -> R {
        let mut x0 = [[S::ZERO; NX]; B];
        let mut targets: [Option<&Trajectory<S, NX, NU, H>>; B] = [None; B];
        let mut duals = [&self.dual; B];
        x0[0] = self.x0;
        if self.has_global {
            targets[0] = Some(&self.global);
        }
        let (tick, max_age) = (self.tick, self.config.max_age);
        for (k, n) in self.neighbours.iter().enumerate() {
            x0[k + 1] = n.x0;
            targets[k + 1] = n
                .global
                .as_ref()
                .filter(|g| tick.wrapping_sub(g.tick) <= max_age)
                .map(|g| &g.value);
            duals[k + 1] = &n.dual;
        }
        let mut silent = [[S::ZERO; 3]; B];
        for (k, s) in self.silent.iter().enumerate() {
            silent[k] = s.position;
        }
        // Approaching agents beyond the neighbourhood, with their announced plans if known.
        #[cfg(feature = "interaction")]
        let passing: Vec<Passing<S, NX, NU, H>, B> = self
            .watched
            .passing()
            .iter()
            .map(|(id, x)| {
                let plan = announced(&self.neighbours, &self.watched, *id, (tick, max_age));
                (*x, plan)
            })
            .collect();
        #[cfg(not(feature = "interaction"))]
        let passing: [Passing<S, NX, NU, H>; 0] = [];
        let problem = LocalProblem {
            dynamics,
            cost,
            config: &self.config,
            blocks: 1 + self.neighbours.len(),
            x0,
            targets,
            duals,
            silent: &silent[..self.silent.len()],
            passing: &passing,
        };
        f(&problem)
    }

    /// [`Agent::dual_update`](super::Agent::dual_update); the copies are rolled out with `dynamics`
    /// from their plans in `solver`.
    pub(super) fn dual_update<D: Dynamics<S, NX, NU>, const M: usize>(
        &mut self,
        dynamics: &D,
        solver: &Solver<S, NU, B, H, M>,
    ) -> Residual<S> {
        let horizon = self.config.ss.horizon;
        let (rho, mu) = (self.config.rho, self.config.mu);
        let mut residual_sq = (S::ZERO, S::ZERO);
        let own = self.own_trajectory(dynamics, solver);
        let mut add = |(a, b): (S, S)| {
            residual_sq.0 += a;
            residual_sq.1 += b;
        };
        if self.has_global {
            add(dual_step(
                &mut self.dual,
                &own,
                &self.global,
                rho,
                mu,
                horizon,
            ));
        }
        for k in 0..self.neighbours.len() {
            let n = self.neighbours[k];
            let Some(global) = n.global.filter(|g| self.fresh(g.tick)) else {
                continue;
            };
            let copy = Trajectory::rollout(dynamics, self.config.dt, &n.x0, solver.plan(k + 1));
            add(dual_step(
                &mut self.neighbours[k].dual,
                &copy,
                &global.value,
                rho,
                mu,
                horizon,
            ));
        }
        Residual {
            states: residual_sq.0.sqrt(),
            controls: residual_sq.1.sqrt(),
        }
    }
}

/// `dual += (rho (x - y), mu (u - z))`; returns `(sum |x - y|^2, sum |u - z|^2)`.
fn dual_step<S: Scalar, const NX: usize, const NU: usize, const H: usize>(
    dual: &mut Trajectory<S, NX, NU, H>,
    traj: &Trajectory<S, NX, NU, H>,
    global: &Trajectory<S, NX, NU, H>,
    rho: S,
    mu: S,
    horizon: usize,
) -> (S, S) {
    let (mut sx, mut su) = (S::ZERO, S::ZERO);
    for t in 0..horizon.min(H) {
        for k in 0..NX {
            let d = traj.x[t][k] - global.x[t][k];
            dual.x[t][k] += rho * d;
            sx += d * d;
        }
        for k in 0..NU {
            let d = traj.u[t][k] - global.u[t][k];
            dual.u[t][k] += mu * d;
            su += d * d;
        }
    }
    (sx, su)
}

/// The local problem of one ADMM round: own block and copies, rolled out side by side. The
/// stochastic search rolls it out itself (its [`Rollout`]); a
/// [`LocalSolver`](super::LocalSolver) reads it through its methods (the module `hook`).
pub struct LocalProblem<
    'a,
    S,
    D,
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const B: usize,
    const H: usize,
> {
    pub(super) dynamics: &'a D,
    pub(super) cost: &'a TrackingCost<S, NX, NU, NO>,
    pub(super) config: &'a AgentConfig<S, NU>,
    pub(super) blocks: usize,
    pub(super) x0: [[S; NX]; B],
    /// Global of each block, if one is known.
    pub(super) targets: [Option<&'a Trajectory<S, NX, NU, H>>; B],
    pub(super) duals: [&'a Trajectory<S, NX, NU, H>; B],
    /// Silent former neighbours: static agents at these positions.
    pub(super) silent: &'a [[S; 3]],
    /// Approaching agents beyond the neighbourhood.
    pub(super) passing: &'a [Passing<'a, S, NX, NU, H>],
}

/// An approaching agent beyond the neighbourhood: its state at the start of the tick and its
/// announced plan (`None`: not heard, it counts as standing where it is).
pub(super) type Passing<'a, S, const NX: usize, const NU: usize, const H: usize> =
    ([S; NX], Option<&'a Trajectory<S, NX, NU, H>>);

impl<S, D, const NX: usize, const NU: usize, const NO: usize, const B: usize, const H: usize>
    Rollout<S, NU, B> for LocalProblem<'_, S, D, NX, NU, NO, B, H>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    type State = [[[S; LANES]; NX]; B];

    fn blocks(&self) -> usize {
        self.blocks
    }

    fn check_input(&self) -> Result<(), SolveError> {
        if self.x0[..self.blocks]
            .iter()
            .flatten()
            .all(|v| v.is_finite())
        {
            Ok(())
        } else {
            Err(SolveError::NonFiniteInput)
        }
    }

    fn initial(&self) -> Self::State {
        self.x0.map(|x| x.map(|v| [v; LANES]))
    }

    #[inline(always)]
    fn step(
        &self,
        t: usize,
        state: &mut Self::State,
        u: &[[[S; LANES]; NU]; B],
        scores: &mut LaneScores<S>,
    ) {
        let before = self.dynamics.position_lanes(&state[0]);
        self.dynamics
            .step_lanes(&mut state[0], &u[0], self.config.dt);
        // Own tracking cost and obstacles.
        scores.add_costs(&self.cost.stage_lanes(&state[0], &u[0]));
        let after = self.dynamics.position_lanes(&state[0]);
        if !self.cost.obstacles().is_empty() {
            self.cost
                .add_obstacle_hits_lanes(&before, &after, &mut scores.collisions);
        }
        // Collisions with each copy, continuously over the step (relative motion is linear).
        let reach = collision_reach(
            self.cost.agent_radius,
            self.cost.agent_radius,
            self.config.safety_margin,
        );
        let interaction = &self.config.interaction;
        let own = (&before, &after);
        for b in 1..self.blocks {
            let before_copy = self.dynamics.position_lanes(&state[b]);
            self.dynamics
                .step_lanes(&mut state[b], &u[b], self.config.dt);
            let after_copy = self.dynamics.position_lanes(&state[b]);
            let copy = (&before_copy, &after_copy);
            interaction.add_pair_lanes(self.config.escape_contacts, own, copy, reach, scores);
            if let Some(g) = self.targets[b]
                .filter(|_| cfg!(feature = "interaction") && self.config.avoid_globals)
            {
                self.add_announced_hits(t, &self.x0[b], Some(g), &before, &after, reach, scores);
            }
        }
        // Silent former neighbours stand still where they were last heard.
        for p in self.silent {
            let at = p.map(|v| [v; LANES]);
            let still = (&at, &at);
            interaction.add_pair_lanes(self.config.escape_contacts, own, still, reach, scores);
        }
        if cfg!(feature = "interaction") {
            for (x0, g) in self.passing {
                self.add_announced_hits(t, x0, *g, &before, &after, reach, scores);
            }
        }
        // Consensus terms: lam' (x - y) + rho/2 |x - y|^2 + xi' (u - z) + mu/2 |u - z|^2.
        let half = S::from_f64(0.5);
        let (half_rho, half_mu) = (half * self.config.rho, half * self.config.mu);
        for b in 0..self.blocks {
            let Some(target) = self.targets[b] else {
                continue;
            };
            let dual = self.duals[b];
            let mut term = [S::ZERO; LANES];
            for k in 0..NX {
                let (y, lam) = (target.x[t][k], dual.x[t][k]);
                for l in 0..LANES {
                    let d = state[b][k][l] - y;
                    term[l] += d * (lam + half_rho * d);
                }
            }
            for k in 0..NU {
                let (z, xi) = (target.u[t][k], dual.u[t][k]);
                for l in 0..LANES {
                    let d = u[b][k][l] - z;
                    term[l] += d * (xi + half_mu * d);
                }
            }
            scores.add_costs(&term);
        }
    }

    fn terminal(&self, state: &Self::State, scores: &mut LaneScores<S>) {
        scores.add_costs(&self.cost.terminal_lanes(&state[0]));
    }
}

impl<S, D, const NX: usize, const NU: usize, const NO: usize, const B: usize, const H: usize>
    LocalProblem<'_, S, D, NX, NU, NO, B, H>
where
    S: Scalar,
    D: Dynamics<S, NX, NU>,
{
    /// The robot model.
    pub fn dynamics(&self) -> &D {
        self.dynamics
    }

    /// The robot's tracking cost: weights, goal, radius and obstacles (block 0's cost; the
    /// copies carry only their consensus terms).
    pub fn cost(&self) -> &TrackingCost<S, NX, NU, NO> {
        self.cost
    }

    /// The agent's configuration: the planning step `dt`, `rho`, `mu`, the safety margin, and
    /// in `ss` the horizon and the control bounds.
    pub fn config(&self) -> &AgentConfig<S, NU> {
        self.config
    }

    /// The steps of every plan.
    pub fn horizon(&self) -> usize {
        self.config.ss.horizon.min(H)
    }

    /// The blocks: 1 + the neighbours of this tick.
    pub fn blocks(&self) -> usize {
        self.blocks
    }

    /// Block `b` (`None` past [`LocalProblem::blocks`]).
    pub fn block(&self, b: usize) -> Option<Block<'_, S, NX, NU, H>> {
        (b < self.blocks).then(|| Block {
            x0: self.x0[b],
            global: self.targets[b],
            dual: self.duals[b],
        })
    }

    /// Former neighbours gone silent: the own plan keeps clear of them standing at these
    /// positions.
    pub fn silent(&self) -> &[[S; 3]] {
        self.silent
    }

    /// The global of copy block `b` that the own plan keeps clear of as well as of the copy
    /// (`AgentConfig::avoid_globals`, with dss-core's `interaction` feature); `None` otherwise.
    pub fn announced(&self, b: usize) -> Option<&Trajectory<S, NX, NU, H>> {
        let avoid = cfg!(feature = "interaction") && self.config.avoid_globals;
        (avoid && b >= 1 && b < self.blocks)
            .then_some(self.targets[b])
            .flatten()
    }

    /// Approaching agents beyond the neighbourhood that the own plan keeps clear of: the state
    /// each was heard at this tick and its announced global (`None`: it stands there). Empty
    /// without dss-core's `interaction` feature or approach selection.
    pub fn passing(&self) -> &[([S; NX], Option<&Trajectory<S, NX, NU, H>>)] {
        self.passing
    }

    /// Collisions of the own motion `before -> after` over step `t` with an agent that
    /// announced the global `g` from state `x0` (a neighbour's under
    /// [`AgentConfig::avoid_globals`], an approaching agent's beyond the neighbourhood), or that
    /// stands at `x0` if `g` is `None`. Out of
    /// line: the paper's method never calls it, and inlined into every rollout step it would
    /// cost the firmware its flash.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn add_announced_hits(
        &self,
        t: usize,
        x0: &[S; NX],
        g: Option<&Trajectory<S, NX, NU, H>>,
        before: &[[S; LANES]; 3],
        after: &[[S; LANES]; 3],
        reach: S,
        scores: &mut LaneScores<S>,
    ) {
        let (from, to) = match g {
            Some(g) if t > 0 => (&g.x[t - 1], &g.x[t]),
            Some(g) => (x0, &g.x[t]),
            None => (x0, x0),
        };
        let p0 = self.dynamics.position(from).map(|v| [v; LANES]);
        let p1 = self.dynamics.position(to).map(|v| [v; LANES]);
        let hits = contact_lanes(
            self.config.escape_contacts,
            (before, after),
            (&p0, &p1),
            reach,
        );
        scores.add_collisions(&hits);
    }
}
