//! Stochastic search: Config / Workspace / solve.
//!
//! The decision is a mean control sequence `zeta` of `B` blocks (one block per robot whose
//! controls are searched: 1 for a single agent, 1 + neighbours under ADMM), each `horizon x NU`.
//! One iteration:
//! 1. **Pass 1.** For every sample `m`: draw `eps_m` from the sample's own noise stream, roll
//!    out `u_m = clamp(zeta + eps_m)` and keep only its cost `c_m` and collision count `n_m`.
//! 2. **Threshold.** The best valid sample is the least `(n, c)` in lexicographic order. Each
//!    sample's shifted cost is `dj = penalty * (n - n_best) + (c - c_best)` (the cost difference
//!    clipped at zero when `n > n_best`, so that a sample with more collisions never ranks above
//!    the best); forming the *difference* keeps a `1e10` penalty from swamping the cost in `f32`
//!    and from overflowing narrow types. For shapes with an elite fraction, `gamma` is the elite
//!    quantile of `dj`, found by selection (no sort).
//! 3. **Pass 2.** Regenerate each weighted sample's noise from its stream (no `M x H x NU`
//!    storage) and accumulate `sum w_m (u_m - zeta)`; then
//!    `zeta <- zeta + alpha * sum w_m (u_m - zeta) / sum w_m`.
//!
//! **MPPI in one pass.** MPPI weighs every sample, so pass 2 would draw all of them again.
//! Instead pass 1 keeps each chunk's controls and adds its samples to the sums at once, with
//! weights relative to the best sample so far, rescaling the sums when a better one turns up
//! (online log-sum-exp). Only samples with more collisions than the final best, which no
//! penalty near the default gives any weight, are left to pass 2.
//!
//! The workspace is `O(M + B H NU)`: costs, collision counts and a selection buffer per sample
//! and two `B x H x NU` arrays. For the unicycle at M = 1024, H = 30 in `f32` it is about 12 KiB.
//!
//! **Non-finite samples.** A sample whose cost is NaN or infinite (a diverging rollout, a NaN in
//! the dynamics) is excluded: it gets no weight and is counted in
//! [`SsStatus::rejected_samples`]. If every sample of an iteration is excluded the plan is left
//! as it was and the iteration is counted in [`SsStatus::skipped_iterations`]. The plan is
//! therefore always finite. A non-finite *input* (initial state) is a [`SolveError`].

use core::ops::Range;

use crate::cost::ControlBounds;
use crate::error::{require_non_negative, ConfigError, SolveError};
use crate::isa::Isa;
use crate::noise::{LaneStreams, NoiseKey, NORMAL_FRAC_BITS};
use crate::scalar::Scalar;
use crate::select::select_nth;
use crate::shape::Shape;

/// Samples whose noise is drawn and rolled out side by side. Any value gives the same results
/// (each sample has its own stream, sums run in sample order): 16 with the `host` feature (two
/// AVX2 registers or one AVX-512 register of `f32`; the faster width on the host, see
/// docs/performance.md), 8 without (a smaller stack for firmware).
#[cfg(feature = "host")]
pub const LANES: usize = 16;
/// Samples whose noise is drawn and rolled out side by side. Any value gives the same results
/// (each sample has its own stream, sums run in sample order): 16 with the `host` feature, 8
/// without (a smaller stack for firmware).
#[cfg(not(feature = "host"))]
pub const LANES: usize = 8;

/// One step's controls of a chunk's samples, lane-wise: `[block][control][lane]`.
type StepControls<S, const NU: usize, const B: usize> = [[[S; LANES]; NU]; B];

/// The controls of one chunk's samples over the horizon, step by step (MPPI keeps them for its
/// one pass).
type ChunkControls<S, const NU: usize, const B: usize, const H: usize> =
    [StepControls<S, NU, B>; H];

/// Scores of one chunk of `LANES` samples: cost and collision count per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneScores<S> {
    /// Cost in cost units, per lane.
    pub cost: [S; LANES],
    /// Collisions per lane (each weighs [`SsConfig::collision_penalty`]).
    pub collisions: [u32; LANES],
}

impl<S: Scalar> LaneScores<S> {
    /// All zero.
    pub const fn new() -> Self {
        Self {
            cost: [S::ZERO; LANES],
            collisions: [0; LANES],
        }
    }

    /// Adds one cost per lane.
    #[inline(always)]
    pub fn add_costs(&mut self, cost: &[S; LANES]) {
        for l in 0..LANES {
            self.cost[l] += cost[l];
        }
    }

    /// Adds one collision to each lane where `hits` is true (saturating).
    #[inline(always)]
    pub fn add_collisions(&mut self, hits: &[bool; LANES]) {
        for l in 0..LANES {
            self.collisions[l] = self.collisions[l].saturating_add(hits[l] as u32);
        }
    }
}

impl<S: Scalar> Default for LaneScores<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// The problem the search scores samples against: it rolls out `LANES` control sequences side
/// by side, step by step (structure of arrays, so that the compiler can vectorise across
/// samples; lane `l` must not depend on any other lane).
///
/// `B` is the number of control blocks the workspace holds; [`Rollout::blocks`] may use fewer.
pub trait Rollout<S: Scalar, const NU: usize, const B: usize> {
    /// The rolled-out state of `LANES` samples (for a single agent `[[S; LANES]; NX]`).
    type State: Copy;

    /// Number of blocks in use, 1 to `B`.
    fn blocks(&self) -> usize {
        B
    }
    /// Checks the problem's input (initial state, references) before a solve.
    fn check_input(&self) -> Result<(), SolveError>;
    /// The state at the start of every rollout, in every lane.
    fn initial(&self) -> Self::State;
    /// Applies the controls of step `t`, `u[block][control][lane]` (unused blocks hold zeros),
    /// and adds each lane's step cost and collisions to `scores`. A rollout must let non-finite
    /// states show up as a non-finite cost.
    fn step(
        &self,
        t: usize,
        state: &mut Self::State,
        u: &[[[S; LANES]; NU]; B],
        scores: &mut LaneScores<S>,
    );
    /// Adds the terminal cost (and collisions) of each lane's final state.
    fn terminal(&self, state: &Self::State, scores: &mut LaneScores<S>);
}

/// Stochastic-search settings. [`SsConfig::new`] fills the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SsConfig<S, const NU: usize> {
    /// Samples per iteration, `1..=M` (paper: 1024).
    pub samples: usize,
    /// Planning horizon in steps, `1..=H` (paper: 30).
    pub horizon: usize,
    /// SS iterations per solve, at least 1 (paper, distributed: 2).
    pub iterations: usize,
    /// Sampling standard deviation per control, > 0 (paper, unicycle: 0.8, 0.8).
    pub sigma: [S; NU],
    /// Step size in `(0, 1]` (default 1: the mean moves to the weighted sample mean).
    pub alpha: S,
    /// Shape function (default Tsallis, q = 0.5, 10 % elite).
    pub shape: Shape<S>,
    /// Penalty per collision, >= 0 (default 1e10, as in the paper).
    pub collision_penalty: S,
    /// Box bounds on the controls, applied to every sample (default none).
    pub bounds: Option<ControlBounds<S, NU>>,
    /// Whether sample 0 is the current mean itself, without noise (default true), so that an
    /// iteration can always keep the plan it started from.
    pub include_mean: bool,
}

impl<S: Scalar, const NU: usize> SsConfig<S, NU> {
    /// A configuration with the given sizes and noise and the documented defaults otherwise.
    pub fn new(samples: usize, horizon: usize, iterations: usize, sigma: [S; NU]) -> Self {
        Self {
            samples,
            horizon,
            iterations,
            sigma,
            alpha: S::ONE,
            shape: Shape::tsallis_default(),
            collision_penalty: S::from_f64(1e10),
            bounds: None,
            include_mean: true,
        }
    }

    /// The all-zero configuration of an unconfigured solver ([`Solver::unconfigured`]): no
    /// samples, no horizon, no iterations. Not valid: a solve with it does nothing.
    pub(crate) const fn unset() -> Self {
        Self {
            samples: 0,
            horizon: 0,
            iterations: 0,
            sigma: [S::ZERO; NU],
            alpha: S::ZERO,
            shape: Shape::Mppi { eta: S::ZERO },
            collision_penalty: S::ZERO,
            bounds: None,
            include_mean: false,
        }
    }

    /// Checks every field against the capacities `M` (samples) and `H` (horizon).
    pub fn validate<const H: usize, const M: usize>(&self) -> Result<(), ConfigError> {
        check_count("samples", self.samples, M)?;
        check_count("horizon", self.horizon, H)?;
        if self.iterations == 0 {
            return Err(ConfigError::NotPositive {
                field: "iterations",
            });
        }
        if !self.sigma.iter().all(|s| s.is_finite() && *s > S::ZERO) {
            return Err(ConfigError::NotPositive { field: "sigma" });
        }
        if !self.alpha.is_finite() || self.alpha <= S::ZERO || self.alpha > S::ONE {
            return Err(ConfigError::OutOfRange {
                field: "alpha",
                valid: "(0, 1]",
            });
        }
        require_non_negative("collision_penalty", self.collision_penalty)?;
        if let Some(bounds) = &self.bounds {
            bounds.validate()?;
        }
        self.shape.validate()
    }
}

fn check_count(field: &'static str, value: usize, capacity: usize) -> Result<(), ConfigError> {
    if value == 0 {
        Err(ConfigError::NotPositive { field })
    } else if value > capacity {
        Err(ConfigError::ExceedsCapacity {
            field,
            value,
            capacity,
        })
    } else {
        Ok(())
    }
}

/// How a solve went. Not converging is reported here, not as an error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SsStatus<S> {
    /// Iterations run.
    pub iterations: u32,
    /// Iterations that found no valid sample and left the plan unchanged.
    pub skipped_iterations: u32,
    /// Samples excluded for a non-finite cost, over all iterations.
    pub rejected_samples: u32,
    /// Samples with a positive weight in the last update.
    pub weighted_samples: u32,
    /// Cost of the best sample of the last iteration that had a valid sample.
    pub best_cost: S,
    /// Collisions of that sample.
    pub best_collisions: u32,
}

/// Per-sample scores and the plan; everything a solve needs, with no allocation.
#[derive(Clone, Debug)]
pub struct Workspace<S, const NU: usize, const B: usize, const H: usize, const M: usize> {
    plan: [[[S; NU]; H]; B],
    step_sum: [[[S; NU]; H]; B],
    costs: [S; M],
    collisions: [u16; M],
    shifted: [S; M],
}

impl<S: Scalar, const NU: usize, const B: usize, const H: usize, const M: usize>
    Workspace<S, NU, B, H, M>
{
    /// All zero: the workspace of a new solver.
    const fn zeroed() -> Self {
        const {
            assert!(
                NU > 0 && B > 0 && H > 0 && M > 0,
                "capacities must be positive"
            );
            assert!(M <= u32::MAX as usize, "sample indices are u32");
        }
        Self {
            plan: [[[S::ZERO; NU]; H]; B],
            step_sum: [[[S::ZERO; NU]; H]; B],
            costs: [S::ZERO; M],
            collisions: [0; M],
            shifted: [S::ZERO; M],
        }
    }
}

/// Stochastic-search solver: a validated [`SsConfig`] and its [`Workspace`].
///
/// Capacities: `NU` controls per block, `B` blocks, horizon `H`, samples `M`.
#[derive(Clone, Debug)]
pub struct Solver<S, const NU: usize, const B: usize, const H: usize, const M: usize> {
    config: SsConfig<S, NU>,
    ws: Workspace<S, NU, B, H, M>,
}

/// Declares a method `$name` of [`Solver`] that is [`Solver::iterate`] compiled with the target
/// features `$features` (host builds on x86-64; `Solver::iterate_on` calls it only after
/// [`Isa::available`] has found them on the CPU).
macro_rules! iterate_with {
    ($(#[$doc:meta])* $name:ident, $features:literal) => {
        $(#[$doc])*
        #[cfg(all(feature = "host", target_arch = "x86_64"))]
        #[target_feature(enable = $features)]
        fn $name<R: Rollout<S, NU, B>>(
            &mut self,
            problem: &R,
            blocks: usize,
            digest: u64,
            status: &mut SsStatus<S>,
        ) {
            self.iterate(problem, blocks, digest, status);
        }
    };
}

impl<S: Scalar, const NU: usize, const B: usize, const H: usize, const M: usize>
    Solver<S, NU, B, H, M>
{
    /// A solver with a zero plan, or the field that is wrong. The same as
    /// [`Solver::unconfigured`] followed by [`Solver::configure`], built straight into the
    /// returned value (a solver is large: 10.8 KB at M = 1024, H = 30).
    pub fn new(config: SsConfig<S, NU>) -> Result<Self, ConfigError> {
        config.validate::<H, M>()?;
        Ok(Self {
            config,
            ws: Workspace::zeroed(),
        })
    }

    /// A solver whose plan holds `u` (clamped to the bounds) at every step of every block:
    /// [`Solver::new`] followed by [`Solver::reset`].
    pub fn at_rest(config: SsConfig<S, NU>, u: [S; NU]) -> Result<Self, ConfigError> {
        let mut solver = Self::new(config)?;
        solver.reset(u);
        Ok(solver)
    }

    /// A solver that is not configured yet: every field zero (a `static` of it costs no flash),
    /// no samples and no horizon, so that a solve does nothing and every plan is empty.
    /// [`Solver::configure`] makes it usable, in place.
    pub const fn unconfigured() -> Self {
        Self {
            config: SsConfig::unset(),
            ws: Workspace::zeroed(),
        }
    }

    /// (Re)configures the solver in place, as [`Solver::new`] builds it: validates `config`,
    /// then zeros the plan and the workspace. On error nothing changes. No part of the
    /// workspace passes through the stack, so a solver in a `static` (or inside an agent in
    /// one) can be set up on a small stack.
    pub fn configure(&mut self, config: SsConfig<S, NU>) -> Result<(), ConfigError> {
        config.validate::<H, M>()?;
        self.config = config;
        let ws = &mut self.ws;
        ws.plan.as_flattened_mut().fill([S::ZERO; NU]);
        ws.step_sum.as_flattened_mut().fill([S::ZERO; NU]);
        ws.costs.fill(S::ZERO);
        ws.collisions.fill(0);
        ws.shifted.fill(S::ZERO);
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &SsConfig<S, NU> {
        &self.config
    }

    /// Replaces the configuration after validating it; the plan is kept.
    pub fn set_config(&mut self, config: SsConfig<S, NU>) -> Result<(), ConfigError> {
        config.validate::<H, M>()?;
        self.config = config;
        Ok(())
    }

    /// Sets every step of every block to `u` (clamped to the bounds).
    pub fn reset(&mut self, u: [S; NU]) {
        let u = self.clamped(u);
        for block in self.ws.plan.iter_mut() {
            *block = [u; H];
        }
    }

    /// Sets block `b`'s plan to `u` for every step (clamped); `false` if `b >= B`.
    pub fn reset_block(&mut self, b: usize, u: [S; NU]) -> bool {
        let u = self.clamped(u);
        match self.ws.plan.get_mut(b) {
            Some(block) => {
                *block = [u; H];
                true
            }
            None => false,
        }
    }

    /// Swaps the plans of blocks `a` and `b` (nothing if either is `>= B`).
    pub(crate) fn swap_blocks(&mut self, a: usize, b: usize) {
        if a < B && b < B {
            self.ws.plan.swap(a, b);
        }
    }

    fn clamped(&self, mut u: [S; NU]) -> [S; NU] {
        if let Some(bounds) = &self.config.bounds {
            bounds.clamp(&mut u);
        }
        u
    }

    /// The plan of block `b` over the horizon (empty if `b >= B`).
    pub fn plan(&self, b: usize) -> &[[S; NU]] {
        match self.ws.plan.get(b) {
            Some(block) => &block[..self.config.horizon],
            None => &[],
        }
    }

    /// Mutable plan of block `b` over the horizon (empty if `b >= B`); values written here
    /// should respect the bounds.
    pub fn plan_mut(&mut self, b: usize) -> &mut [[S; NU]] {
        let horizon = self.config.horizon;
        match self.ws.plan.get_mut(b) {
            Some(block) => &mut block[..horizon],
            None => &mut [],
        }
    }

    /// The first control of block `b` (the one to apply now); zeros if `b >= B`.
    pub fn first_control(&self, b: usize) -> [S; NU] {
        self.plan(b).first().copied().unwrap_or([S::ZERO; NU])
    }

    /// Warm start for the next tick: every block drops its first step and repeats its last.
    pub fn shift(&mut self) {
        // `max(1)`: an unconfigured solver (horizon 0) has nothing to shift.
        let horizon = self.config.horizon.max(1);
        for block in self.ws.plan.iter_mut() {
            block.copy_within(1..horizon, 0);
        }
    }

    /// Runs [`SsConfig::iterations`] iterations on `problem`, drawing noise from `key` (its
    /// `iteration` field is set per iteration), with the iteration compiled for the widest
    /// instruction set the CPU has ([`Isa::best`]).
    pub fn solve<R: Rollout<S, NU, B>>(
        &mut self,
        problem: &R,
        key: NoiseKey,
    ) -> Result<SsStatus<S>, SolveError> {
        self.solve_on(Isa::best(), problem, key)
    }

    /// [`Solver::solve`] with the iteration compiled for `isa`, or for the baseline where `isa`
    /// is not [available](Isa::available). Every level gives the same bits.
    pub fn solve_on<R: Rollout<S, NU, B>>(
        &mut self,
        isa: Isa,
        problem: &R,
        key: NoiseKey,
    ) -> Result<SsStatus<S>, SolveError> {
        problem.check_input()?;
        let blocks = problem.blocks();
        if blocks == 0 || blocks > B {
            return Err(SolveError::BlockCount {
                requested: blocks,
                capacity: B,
            });
        }
        let mut status = SsStatus::default();
        for iteration in 0..self.config.iterations {
            let digest = key.with_iteration(iteration as u32).digest();
            self.iterate_on(isa, problem, blocks, digest, &mut status);
            status.iterations += 1;
        }
        Ok(status)
    }

    /// One iteration, compiled for `isa` if the CPU has it, else for the baseline.
    #[allow(unsafe_code)]
    #[inline]
    fn iterate_on<R: Rollout<S, NU, B>>(
        &mut self,
        isa: Isa,
        problem: &R,
        blocks: usize,
        digest: u64,
        status: &mut SsStatus<S>,
    ) {
        #[cfg(all(feature = "host", target_arch = "x86_64"))]
        {
            if isa == Isa::Avx512 && isa.available() {
                // SAFETY: `available` has just checked that the CPU has every feature the
                // function is compiled for; nothing else about the call is unsafe.
                return unsafe { self.iterate_avx512(problem, blocks, digest, status) };
            }
            if isa == Isa::Avx2 && isa.available() {
                // SAFETY: as above, for AVX2.
                return unsafe { self.iterate_avx2(problem, blocks, digest, status) };
            }
        }
        let _ = isa;
        self.iterate(problem, blocks, digest, status);
    }

    iterate_with! {
        /// [`Solver::iterate`] compiled for AVX2 (no `fma`: see [`crate::isa`]).
        iterate_avx2, "avx2"
    }

    iterate_with! {
        /// [`Solver::iterate`] compiled for AVX-512 (LLVM counts `fma` in it, but Rust's float
        /// operations are never contracted into fused ones: see [`crate::isa`]).
        iterate_avx512, "avx512f,avx512bw,avx512dq,avx512vl"
    }

    /// One iteration: score every sample, weigh them, move the plan. With `host`, inlined into
    /// each of the instruction-set wrappers, so that each compiles it (and the rollout) for its
    /// features; firmware leaves the inlining to the compiler (flash).
    #[cfg_attr(feature = "host", inline(always))]
    fn iterate<R: Rollout<S, NU, B>>(
        &mut self,
        problem: &R,
        blocks: usize,
        digest: u64,
        status: &mut SsStatus<S>,
    ) {
        // A constant for single-agent solvers, so that the block loops vanish.
        let blocks = if B == 1 { 1 } else { blocks };
        for block in self.ws.step_sum[..blocks].iter_mut() {
            *block = [[S::ZERO; NU]; H];
        }
        let mppi = match self.config.shape {
            Shape::Mppi { eta } => Some(eta),
            _ => None,
        };
        match mppi {
            Some(eta) => self.score_and_accumulate(problem, blocks, digest, eta),
            None => self.score_samples(
                problem,
                blocks,
                digest,
                &mut [[[[S::ZERO; LANES]; NU]; B]],
                None,
            ),
        }
        let Some((weight_sum, best_collisions)) = self.weigh_samples(status) else {
            status.skipped_iterations += 1;
            return;
        };
        if mppi.is_some() {
            // The samples at the best collision count are in the step sums already.
            for m in 0..self.config.samples {
                if self.ws.collisions[m] == best_collisions {
                    self.ws.shifted[m] = S::ZERO;
                }
            }
        }
        self.accumulate_weighted(blocks, digest);
        // The best sample's weight is positive (see `shape`), so weight_sum > 0 here.
        if weight_sum > S::ZERO {
            let gain = self.config.alpha / weight_sum;
            for b in 0..blocks {
                for t in 0..self.config.horizon {
                    for j in 0..NU {
                        self.ws.plan[b][t][j] += gain * self.ws.step_sum[b][t][j];
                    }
                }
            }
        }
    }

    /// MPPI's pass: [`Solver::score_samples`] with each chunk's controls kept, so that every
    /// sample at the best collision count so far enters the step sums as soon as it is scored
    /// (see [`Solver::accumulate_chunk`]); no sample is drawn twice. Its own frame on firmware,
    /// so that the chunk's controls (`LANES x B x H x NU` numbers: 17,280 B for the paper-size
    /// firmware agent) take stack only under MPPI.
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn score_and_accumulate<R: Rollout<S, NU, B>>(
        &mut self,
        problem: &R,
        blocks: usize,
        digest: u64,
        eta: S,
    ) {
        let mut controls: ChunkControls<S, NU, B, H> = [[[[S::ZERO; LANES]; NU]; B]; H];
        self.score_samples(problem, blocks, digest, &mut controls, Some(eta));
    }

    /// Pass 1: rolls out every sample and keeps its scores; under MPPI (`mppi` is its `eta`)
    /// each step's controls go to `controls[t]` and the chunk then enters the step sums,
    /// otherwise `controls[0]` holds the step being rolled out. Samples go in chunks of LANES
    /// whose noise is drawn side by side (vectorised); each sample's numbers are those of its
    /// own stream. One copy on firmware for both callers (flash).
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn score_samples<R: Rollout<S, NU, B>>(
        &mut self,
        problem: &R,
        blocks: usize,
        digest: u64,
        controls: &mut [StepControls<S, NU, B>],
        mppi: Option<S>,
    ) {
        let samples = self.config.samples;
        let mut best = None;
        for first in (0..samples).step_by(LANES) {
            let count = (samples - first).min(LANES);
            let mut streams = LaneStreams::<LANES>::new(digest, first as u32);
            let mut state = problem.initial();
            let mut scores = LaneScores::new();
            let mut eps = [[[S::ZERO; LANES]; NU]; B];
            for t in 0..self.config.horizon {
                self.draw_noise(&mut eps, &mut streams, blocks, first == 0);
                let u = &mut controls[if mppi.is_some() { t } else { 0 }];
                self.sample_controls(u, &eps, blocks, t);
                problem.step(t, &mut state, u, &mut scores);
            }
            problem.terminal(&state, &mut scores);
            for lane in 0..count {
                self.ws.costs[first + lane] = scores.cost[lane];
                self.ws.collisions[first + lane] =
                    scores.collisions[lane].min(u16::MAX as u32) as u16;
            }
            if let Some(eta) = mppi {
                self.accumulate_chunk(controls, first, count, blocks, eta, &mut best);
            }
        }
    }

    /// MPPI in one pass: adds `w (u - zeta)` of each of a chunk's samples, in sample order, to
    /// the step sums, with `w = exp(-dj / eta)` relative to the best sample so far, `best`
    /// (lexicographic in collisions, cost). A new best at the same collision count rescales the
    /// sums by its weight relative to the old best (the online log-sum-exp rescaling), one with
    /// fewer collisions restarts them; samples with more collisions than the best are left out
    /// here and, if the final best gives them any weight (not under the default 1e10
    /// penalty), regenerated in pass 2. Each sum sees the same additions and rescalings in the
    /// same sample order whatever LANES is, so the result does not depend on it. Out of line on
    /// firmware (flash).
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn accumulate_chunk(
        &mut self,
        controls: &[StepControls<S, NU, B>],
        first: usize,
        count: usize,
        blocks: usize,
        eta: S,
        best: &mut Option<(u16, S)>,
    ) {
        // Within one collision count the shifted cost is the cost difference.
        let weight = |cost: S, best_cost: S| mppi_weight(cost - best_cost, eta);
        let mut w = [S::ZERO; LANES];
        // Lanes before `pending` are in the sums.
        let mut pending = 0;
        for lane in 0..count {
            let (c, n) = (
                self.ws.costs[first + lane],
                self.ws.collisions[first + lane],
            );
            if !c.is_finite() {
                continue;
            }
            let rescale = match *best {
                Some((bn, _)) if n > bn => continue,
                Some((bn, bc)) if n == bn && bc <= c => None,
                Some((bn, bc)) if n == bn => Some(weight(bc, c)),
                // Fewer collisions than every sample so far: none of those keeps any weight.
                _ => Some(S::ZERO),
            };
            if let Some(rescale) = rescale {
                // The lanes so far are added at the old scale, then everything is rescaled.
                self.add_chunk(controls, &w, pending..lane, blocks);
                pending = lane;
                for block in self.ws.step_sum[..blocks].iter_mut() {
                    for v in block[..self.config.horizon].as_flattened_mut() {
                        *v *= rescale;
                    }
                }
                *best = Some((n, c));
            }
            let Some((_, bc)) = *best else { continue };
            let wl = weight(c, bc);
            if wl > S::ZERO && wl.is_finite() {
                w[lane] = wl;
            }
        }
        self.add_chunk(controls, &w, pending..count, blocks);
    }

    /// Adds `w (u - zeta)` of the `lanes` of a kept chunk to the step sums, every step.
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn add_chunk(
        &mut self,
        controls: &[StepControls<S, NU, B>],
        w: &[S; LANES],
        lanes: Range<usize>,
        blocks: usize,
    ) {
        for (t, u) in controls[..self.config.horizon].iter().enumerate() {
            self.add_step(t, u, w, lanes.clone(), blocks);
        }
    }

    /// The best valid sample (lexicographic in collisions, cost), the elite threshold and every
    /// sample's weight, into the selection buffer; the weight sum and the best sample's
    /// collisions, or `None` if no sample is valid.
    #[cfg_attr(feature = "host", inline(always))]
    fn weigh_samples(&mut self, status: &mut SsStatus<S>) -> Option<(S, u16)> {
        let samples = self.config.samples;
        let mut best: Option<(u16, S)> = None;
        let mut valid = 0u32;
        for (&c, &n) in self.ws.costs[..samples]
            .iter()
            .zip(self.ws.collisions[..samples].iter())
        {
            if !c.is_finite() {
                continue;
            }
            valid += 1;
            best = match best {
                Some((bn, bc)) if (bn, bc) <= (n, c) => Some((bn, bc)),
                _ => Some((n, c)),
            };
        }
        status.rejected_samples += samples as u32 - valid;
        let (best_n, best_c) = best?;
        status.best_cost = best_c;
        status.best_collisions = best_n as u32;
        #[cfg(feature = "interaction")]
        if let Shape::MppiEss { ess } = self.config.shape {
            let (weight_sum, weighted) = self.weigh_by_ess(ess, best_c, best_n);
            status.weighted_samples = weighted;
            return Some((weight_sum, best_n));
        }

        // Threshold at the elite quantile of the shifted costs (invalid samples sort last).
        let penalty = self.config.collision_penalty;
        let shifted = |ws: &Workspace<S, NU, B, H, M>, m: usize| {
            shifted_cost(ws.costs[m], ws.collisions[m], best_c, best_n, penalty)
        };
        let gamma = match self.config.shape.elite() {
            None => S::ZERO,
            Some(elite) => {
                for m in 0..samples {
                    self.ws.shifted[m] = shifted(&self.ws, m);
                }
                let rank = elite_rank(elite, valid);
                select_nth(&mut self.ws.shifted[..samples], rank).unwrap_or(S::ZERO)
            }
        };

        // Weights, into the selection buffer (its order is no longer needed).
        let mut weight_sum = S::ZERO;
        let mut weighted = 0u32;
        for m in 0..samples {
            let dj = shifted(&self.ws, m);
            let w = if dj == S::MAX {
                S::ZERO
            } else {
                self.config.shape.weight(dj, gamma)
            };
            let w = if w > S::ZERO && w.is_finite() {
                weight_sum += w;
                weighted += 1;
                w
            } else {
                S::ZERO
            };
            self.ws.shifted[m] = w;
        }
        status.weighted_samples = weighted;
        Some((weight_sum, best_n))
    }

    /// [`Shape::MppiEss`]'s weights, into the selection buffer: the samples at the best
    /// collision count weigh `exp(-dj / eta)` at the temperature of
    /// [`crate::shape::ess_temperature`], the others 0. The weight sum and the count weighted.
    #[cfg(feature = "interaction")]
    #[cfg_attr(feature = "host", inline(always))]
    fn weigh_by_ess(&mut self, ess: S, best_cost: S, best_collisions: u16) -> (S, u32) {
        let (samples, penalty) = (self.config.samples, self.config.collision_penalty);
        for m in 0..samples {
            let n = self.ws.collisions[m];
            self.ws.shifted[m] = if n == best_collisions {
                shifted_cost(self.ws.costs[m], n, best_cost, best_collisions, penalty)
            } else {
                S::MAX
            };
        }
        let eta = crate::shape::ess_temperature(&self.ws.shifted[..samples], ess);
        let (mut weight_sum, mut weighted) = (S::ZERO, 0u32);
        for w in self.ws.shifted[..samples].iter_mut() {
            *w = if *w == S::MAX {
                S::ZERO
            } else {
                self.config.shape.weight(*w, eta)
            };
            if *w > S::ZERO {
                weight_sum += *w;
                weighted += 1;
            }
        }
        (weight_sum, weighted)
    }

    /// Pass 2: regenerates the weighted samples' noise into the step sums `sum w (u - zeta)`.
    /// The weighted samples are gathered, in sample order, into chunks of LANES (an elite
    /// shape weighs a tenth of them), so the sums run in the same order as over all samples.
    #[cfg_attr(feature = "host", inline(always))]
    fn accumulate_weighted(&mut self, blocks: usize, digest: u64) {
        let mut picked = [0u32; LANES];
        let mut w = [S::ZERO; LANES];
        let mut count = 0;
        let samples = self.config.samples;
        for m in 0..samples {
            let weight = self.ws.shifted[m];
            if weight > S::ZERO {
                picked[count] = m as u32;
                w[count] = weight;
                count += 1;
            }
            // One call site, so that the rollout is inlined (into each instruction set's
            // iteration) once.
            if count == LANES || (count > 0 && m + 1 == samples) {
                // Unused lanes of the last chunk repeat a picked sample with no weight.
                for lane in count..LANES {
                    picked[lane] = picked[0];
                    w[lane] = S::ZERO;
                }
                self.accumulate_steps(&picked, &w, count, blocks, digest);
                count = 0;
            }
        }
    }

    /// Adds `w (u - zeta)` of the first `count` lanes to the step sums, for the samples
    /// `picked` (ascending) with their weights `w`. Firmware keeps it out of line: inlined
    /// into its one call site it costs 200 B of flash at opt-level "s".
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn accumulate_steps(
        &mut self,
        picked: &[u32; LANES],
        w: &[S; LANES],
        count: usize,
        blocks: usize,
        digest: u64,
    ) {
        let mut streams = LaneStreams::<LANES>::of_samples(digest, picked);
        let mut eps = [[[S::ZERO; LANES]; NU]; B];
        let mut u = [[[S::ZERO; LANES]; NU]; B];
        for t in 0..self.config.horizon {
            self.draw_noise(&mut eps, &mut streams, blocks, picked[0] == 0);
            self.sample_controls(&mut u, &eps, blocks, t);
            self.add_step(t, &u, w, 0..count, blocks);
        }
    }

    /// Adds `w (u - zeta)` of step `t` of the `lanes`, in lane order, to the step sums. One
    /// copy on firmware for both passes (flash).
    #[cfg_attr(feature = "host", inline(always))]
    #[cfg_attr(not(feature = "host"), inline(never))]
    fn add_step(
        &mut self,
        t: usize,
        u: &StepControls<S, NU, B>,
        w: &[S; LANES],
        lanes: Range<usize>,
        blocks: usize,
    ) {
        for lane in lanes {
            for b in 0..blocks {
                for j in 0..NU {
                    self.ws.step_sum[b][t][j] += w[lane] * (u[b][j][lane] - self.ws.plan[b][t][j]);
                }
            }
        }
    }

    /// One step's noise `sigma * z` for every block in use and every lane of a chunk; the
    /// noise-free mean sample (sample 0, if configured) gets zeros: it is lane 0 when
    /// `sample_0_in_lane_0`.
    #[inline(always)]
    fn draw_noise(
        &self,
        eps: &mut [[[S; LANES]; NU]; B],
        streams: &mut LaneStreams<LANES>,
        blocks: usize,
        sample_0_in_lane_0: bool,
    ) {
        for b in 0..blocks {
            for j in 0..NU {
                let z = streams.next_q24();
                let sigma = self.config.sigma[j];
                for l in 0..LANES {
                    eps[b][j][l] = sigma * S::from_fixed(z[l], NORMAL_FRAC_BITS);
                }
            }
        }
        if sample_0_in_lane_0 && self.config.include_mean {
            for b in 0..blocks {
                for j in 0..NU {
                    eps[b][j][0] = S::ZERO;
                }
            }
        }
    }

    /// Controls of step `t` of every lane and every block in use: `clamp(zeta + eps)`.
    #[inline(always)]
    fn sample_controls(
        &self,
        u: &mut [[[S; LANES]; NU]; B],
        eps: &[[[S; LANES]; NU]; B],
        blocks: usize,
        t: usize,
    ) {
        for b in 0..blocks {
            let mean = &self.ws.plan[b][t];
            for j in 0..NU {
                for l in 0..LANES {
                    u[b][j][l] = mean[j] + eps[b][j][l];
                }
                if let Some(bounds) = &self.config.bounds {
                    let (lo, hi) = (bounds.lower[j], bounds.upper[j]);
                    for l in 0..LANES {
                        u[b][j][l] = u[b][j][l].clamp_to(lo, hi);
                    }
                }
            }
        }
    }
}

/// MPPI's weight `exp(-dj / eta)` of a cost difference `dj >= 0`. One copy on firmware for the
/// one pass's two uses (flash).
#[cfg_attr(feature = "host", inline(always))]
#[cfg_attr(not(feature = "host"), inline(never))]
fn mppi_weight<S: Scalar>(dj: S, eta: S) -> S {
    Shape::Mppi { eta }.weight(dj, S::ZERO)
}

/// `dj` of a sample (see the module docs); `S::MAX` for an excluded (non-finite) sample.
#[inline]
fn shifted_cost<S: Scalar>(
    cost: S,
    collisions: u16,
    best_cost: S,
    best_collisions: u16,
    penalty: S,
) -> S {
    if !cost.is_finite() {
        return S::MAX;
    }
    let extra = collisions.saturating_sub(best_collisions);
    let dc = cost - best_cost;
    if extra == 0 {
        dc.max(S::ZERO)
    } else {
        // Saturating: penalty * extra can exceed a narrow type's range.
        let p = penalty * S::from_u32(extra as u32);
        let p = if p.is_finite() { p } else { S::MAX };
        let sum = p + dc.max(S::ZERO);
        if sum.is_finite() && sum < S::MAX {
            sum
        } else {
            // Below the exclusion marker, so it still counts as valid, and still ordered by
            // (extra collisions, cost): in [MAX / 2, MAX), one band of MAX / 32 per extra
            // collision (up to 15), the cost difference clipped to the band. In fixed point the
            // penalty saturates for every sample with an extra collision; a constant here would
            // tie them all, and an elite threshold among them would weigh samples that cut
            // through an obstacle (many collisions, low cost). Floats only get here with a
            // penalty near their MAX.
            let band = S::MAX * S::from_f64(1.0 / 32.0);
            let level = S::from_u32(extra.min(15) as u32 - 1);
            S::MAX * S::from_f64(0.5) + band * level + dc.max(S::ZERO).min(band)
        }
    }
}

/// Zero-based rank of the elite threshold among `valid` samples: `ceil(elite * valid) - 1`.
fn elite_rank<S: Scalar>(elite: S, valid: u32) -> usize {
    let n = elite * S::from_u32(valid);
    let mut k = 0u32;
    // Smallest k with k >= n, found without float-to-int casts (fixed-point friendly).
    while S::from_u32(k) < n && k < valid {
        k += 1;
    }
    k.max(1) as usize - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elite_rank_is_the_ceiling() {
        assert_eq!(elite_rank(0.1f32, 1024), 102); // ceil(102.4) = 103 samples
        assert_eq!(elite_rank(1.0f32, 10), 9);
        assert_eq!(elite_rank(1e-6f32, 10), 0);
        assert_eq!(elite_rank(0.5f64, 4), 1);
    }

    #[test]
    fn shifted_cost_orders_collisions_first() {
        let p = 1e10f32;
        assert_eq!(shifted_cost(5.0, 0, 2.0, 0, p), 3.0);
        // One collision more but a lower cost: still at least the penalty worse.
        assert_eq!(shifted_cost(1.0, 1, 2.0, 0, p), 1e10);
        assert_eq!(shifted_cost(f32::NAN, 0, 2.0, 0, p), f32::MAX);
        let huge = shifted_cost(1.0, u16::MAX, 0.0, 0, f32::MAX);
        assert!(huge.is_finite() && huge < f32::MAX);
    }
}
