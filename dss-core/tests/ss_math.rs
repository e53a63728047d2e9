//! Mathematical properties of the stochastic search, on small synthetic problems.

mod common;

use common::{every_shape, plan_error, PerStep};
use dss_core::{
    ConfigError, LaneScores, Mpc, NoiseKey, Rollout, Shape, SolveError, Solver, SsConfig,
    TrackingCost, Unicycle, LANES,
};

/// Cost `scale * sum_t |u_t - target|^2` (+ `collisions_per_step` per step), state = nothing.
struct Bowl {
    target: [f64; 2],
    scale: f64,
    collisions_per_step: u32,
    /// Samples whose first control exceeds this get a NaN cost.
    nan_above: f64,
}

impl Bowl {
    fn new(target: [f64; 2]) -> Self {
        Self {
            target,
            scale: 1.0,
            collisions_per_step: 0,
            nan_above: f64::INFINITY,
        }
    }

    /// The bowl as a rollout.
    fn rollout(&self) -> PerStep<impl Fn([f64; 2]) -> (f64, u32) + '_> {
        PerStep(|u: [f64; 2]| {
            let d0 = u[0] - self.target[0];
            let d1 = u[1] - self.target[1];
            let cost = if u[0] > self.nan_above {
                f64::NAN
            } else {
                self.scale * (d0 * d0 + d1 * d1)
            };
            (cost, self.collisions_per_step)
        })
    }
}

const H: usize = 5;
const M: usize = 512;

fn solver(shape: Shape<f64>, iterations: usize) -> Solver<f64, 2, 1, H, M> {
    let mut config = SsConfig::new(M, H, iterations, [0.5, 0.5]);
    config.shape = shape;
    Solver::new(config).expect("valid")
}

#[test]
fn converges_to_the_bowl_minimiser_with_every_shape() {
    // With a fixed sampling std each update is the minimiser plus noise of about
    // sigma / sqrt(effective samples); a step size alpha < 1 averages successive updates, so the
    // plan settles close to the minimiser.
    let target = [1.3, -0.7];
    let bowl = Bowl::new(target);
    for shape in every_shape(1.0, 0.1) {
        let mut config = SsConfig::new(M, H, 150, [0.5, 0.5]);
        config.shape = shape;
        config.alpha = 0.2;
        let mut s = Solver::<f64, 2, 1, H, M>::new(config).expect("valid");
        let before = plan_error(&s, target);
        s.solve(&bowl.rollout(), NoiseKey::new(3)).expect("finite");
        let after = plan_error(&s, target);
        assert!(before > 1.0, "starts away from the minimiser");
        assert!(after < 0.06, "{shape:?}: max control error {after}");
    }
}

#[test]
fn cem_hard_weights_exactly_the_elite_set() {
    // Continuous costs are distinct almost surely, so the elite set has ceil(0.1 * 512) = 52.
    let bowl = Bowl::new([1.0, 1.0]);
    let mut s = solver(Shape::CemHard { elite: 0.1 }, 1);
    let status = s.solve(&bowl.rollout(), NoiseKey::new(5)).expect("finite");
    assert_eq!(status.weighted_samples, 52);
    let mut s = solver(Shape::CemHard { elite: 1.0 }, 1);
    assert_eq!(
        s.solve(&bowl.rollout(), NoiseKey::new(5))
            .unwrap()
            .weighted_samples,
        M as u32
    );
    // Tsallis gives positive weight to the samples strictly below the threshold: one fewer.
    let mut s = solver(Shape::Tsallis { q: 0.5, elite: 0.1 }, 1);
    assert_eq!(
        s.solve(&bowl.rollout(), NoiseKey::new(5))
            .unwrap()
            .weighted_samples,
        51
    );
}

#[test]
fn weights_stay_finite_for_huge_costs_and_all_in_collision() {
    for scale in [1.0, 1e6, 1e12] {
        for collisions in [0, 3] {
            for shape in every_shape(1.0, 0.1) {
                let bowl = Bowl {
                    scale,
                    collisions_per_step: collisions,
                    ..Bowl::new([1.0, 0.0])
                };
                let mut s = solver(shape, 3);
                let status = s.solve(&bowl.rollout(), NoiseKey::new(9)).expect("finite");
                assert!(status.weighted_samples >= 1);
                assert_eq!(status.skipped_iterations, 0);
                assert_eq!(status.best_collisions, collisions * H as u32);
                for u in s.plan(0) {
                    assert!(
                        u[0].is_finite() && u[1].is_finite(),
                        "{shape:?} scale {scale}: {u:?}"
                    );
                }
                // Every sample collides equally, so the search still optimises the cost.
                assert!(
                    plan_error(&s, [1.0, 0.0]) < 1.0,
                    "{shape:?} {scale} {collisions}"
                );
            }
        }
    }
}

#[test]
fn collision_free_samples_win_over_cheaper_colliding_ones() {
    // A rollout that counts a collision whenever the control is positive: the optimum of the
    // bowl (at +1) is "in collision", so the plan must stay at or below zero.
    let wall = PerStep(|[v]: [f32; 1]| ((v - 1.0) * (v - 1.0), (v > 0.0) as u32));
    let mut config = SsConfig::new(256, 4, 30, [0.3]);
    config.shape = Shape::Mppi { eta: 0.05 };
    let mut s = Solver::<f32, 1, 1, 4, 256>::new(config).unwrap();
    s.reset([-1.0]);
    let status = s.solve(&wall, NoiseKey::new(1)).unwrap();
    assert_eq!(status.best_collisions, 0);
    for u in s.plan(0) {
        assert!(u[0] < 0.05 && u[0] > -0.5, "{u:?}");
    }
}

#[test]
fn non_finite_costs_are_excluded_and_never_reach_the_plan() {
    // Samples with a first control above 0.2 score NaN: about a third of them.
    let bowl = Bowl {
        nan_above: 0.2,
        ..Bowl::new([1.0, 0.0])
    };
    let mut s = solver(Shape::tsallis_default(), 5);
    let status = s
        .solve(&bowl.rollout(), NoiseKey::new(2))
        .expect("finite input");
    assert!(status.rejected_samples > 0);
    assert_eq!(status.skipped_iterations, 0);
    assert!(s
        .plan(0)
        .iter()
        .all(|u| u[0].is_finite() && u[1].is_finite()));

    // Every sample NaN: every iteration is skipped and the plan is untouched.
    let all_nan = Bowl {
        nan_above: f64::NEG_INFINITY,
        ..Bowl::new([1.0, 0.0])
    };
    let mut s = solver(Shape::Mppi { eta: 1.0 }, 4);
    s.reset([0.25, -0.5]);
    let status = s
        .solve(&all_nan.rollout(), NoiseKey::new(2))
        .expect("finite input");
    assert_eq!(status.skipped_iterations, 4);
    assert_eq!(status.rejected_samples, 4 * M as u32);
    assert!(s.plan(0).iter().all(|u| *u == [0.25, -0.5]));
}

#[test]
fn non_finite_state_is_a_typed_error_or_excluded() {
    let cost = TrackingCost::<f32, 3, 2, 0>::new([1.0; 3], [1.0; 3], [0.1; 2], [1.0, 0.0, 0.0]);
    let mut mpc = Mpc::<_, _, 3, 2, 0, 10, 32>::new(
        Unicycle,
        cost,
        0.1,
        SsConfig::new(32, 10, 1, [0.5, 0.5]),
    )
    .unwrap();
    assert_eq!(
        mpc.tick(&[f32::NAN, 0.0, 0.0], NoiseKey::new(1))
            .unwrap_err(),
        SolveError::NonFiniteInput
    );
    // A huge but finite state overflows to infinite costs: all excluded, the plan stays finite.
    let sol = mpc.tick(&[3e38, 0.0, 0.0], NoiseKey::new(1)).unwrap();
    assert_eq!(sol.status.skipped_iterations, 1);
    assert!(sol.control.iter().all(|v| v.is_finite()));
    assert!(mpc.plan().iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn same_key_same_plan_other_key_other_plan() {
    let bowl = Bowl::new([0.5, 0.5]);
    let run = |seed| {
        let mut s = solver(Shape::tsallis_default(), 2);
        s.solve(&bowl.rollout(), NoiseKey::new(seed)).unwrap();
        s.plan(0).to_vec()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn workspace_fits_16_kib_and_grows_only_with_m_plus_h() {
    use core::mem::size_of;
    type Paper = Solver<f32, 2, 1, 30, 1024>;
    assert!(
        size_of::<Paper>() < 16 * 1024,
        "{} bytes",
        size_of::<Paper>()
    );
    // Per sample: a cost (4), a collision count (2) and a selection slot (4) -- nothing per step.
    let per_sample = size_of::<Solver<f32, 2, 1, 30, 2048>>() - size_of::<Paper>();
    assert_eq!(per_sample, 1024 * 10);
    // Per horizon step: plan and accumulator, NU values each -- nothing per sample.
    let per_step = size_of::<Solver<f32, 2, 1, 60, 1024>>() - size_of::<Paper>();
    assert_eq!(per_step, 30 * 2 * 2 * 4);
}

#[test]
fn invalid_configuration_names_the_field() {
    type S = Solver<f32, 2, 1, 30, 64>;
    let good = SsConfig::<f32, 2>::new(64, 30, 2, [0.8, 0.8]);
    assert!(S::new(good).is_ok());
    // The error of `good` changed by `edit`.
    let refused = |edit: fn(&mut SsConfig<f32, 2>)| {
        let mut c = good;
        edit(&mut c);
        S::new(c).unwrap_err()
    };
    use ConfigError::{ExceedsCapacity, Negative, NotPositive, OutOfRange};
    assert_eq!(refused(|c| c.samples = 0), NotPositive { field: "samples" });
    let (field, value, capacity) = ("samples", 65, 64);
    let too_many = ExceedsCapacity {
        field,
        value,
        capacity,
    };
    assert_eq!(refused(|c| c.samples = 65), too_many);
    assert_eq!(refused(|c| c.horizon = 0), NotPositive { field: "horizon" });
    let field = "iterations";
    assert_eq!(refused(|c| c.iterations = 0), NotPositive { field });
    let field = "sigma";
    assert_eq!(refused(|c| c.sigma = [0.8, 0.0]), NotPositive { field });
    assert_eq!(refused(|c| c.sigma = [0.8, -1.0]), NotPositive { field });
    assert_eq!(
        refused(|c| c.sigma = [f32::NAN, 1.0]),
        NotPositive { field }
    );
    let (field, valid) = ("alpha", "(0, 1]");
    assert_eq!(refused(|c| c.alpha = 1.5), OutOfRange { field, valid });
    let field = "collision_penalty";
    assert_eq!(
        refused(|c| c.collision_penalty = f32::INFINITY),
        Negative { field }
    );
    let (field, valid) = ("tsallis.q", "(-inf, 1)");
    let tsallis_q1 = |c: &mut SsConfig<f32, 2>| c.shape = Shape::Tsallis { q: 1.0, elite: 0.1 };
    assert_eq!(refused(tsallis_q1), OutOfRange { field, valid });
    let (field, valid) = ("cem.elite", "(0, 1]");
    let no_elite = |c: &mut SsConfig<f32, 2>| c.shape = Shape::CemHard { elite: 0.0 };
    assert_eq!(refused(no_elite), OutOfRange { field, valid });
    let field = "mppi.eta";
    let cold = |c: &mut SsConfig<f32, 2>| c.shape = Shape::Mppi { eta: 0.0 };
    assert_eq!(refused(cold), NotPositive { field });
    // dt and cost weights are checked by the MPC constructor.
    let cost = TrackingCost::<f32, 3, 2, 0>::new([1.0; 3], [1.0; 3], [0.1; 2], [0.0; 3]);
    let mpc = |dt: f32, cost: TrackingCost<f32, 3, 2, 0>| {
        Mpc::<_, _, 3, 2, 0, 30, 64>::new(Unicycle, cost, dt, good).err()
    };
    assert_eq!(
        mpc(0.0, cost.clone()),
        Some(ConfigError::NotPositive { field: "dt" })
    );
    assert_eq!(
        mpc(f32::NAN, cost.clone()),
        Some(ConfigError::NotPositive { field: "dt" })
    );
    let mut bad = cost.clone();
    bad.q[0] = f32::NAN;
    assert_eq!(mpc(0.02, bad), Some(ConfigError::Negative { field: "q" }));
    assert_eq!(mpc(0.02, cost), None);
    // Messages say which field and why.
    let text = format!(
        "{}",
        ConfigError::ExceedsCapacity {
            field: "samples",
            value: 65,
            capacity: 64
        }
    );
    assert_eq!(text, "`samples` = 65 exceeds the capacity 64");
}

#[test]
fn shift_drops_the_first_step_and_repeats_the_last() {
    let mut s = solver(Shape::cem_default(), 1);
    for (t, u) in s.plan_mut(0).iter_mut().enumerate() {
        *u = [t as f64, -(t as f64)];
    }
    s.shift();
    let plan = s.plan(0);
    assert_eq!(plan[0], [1.0, -1.0]);
    assert_eq!(plan[H - 2], [(H - 1) as f64, -((H - 1) as f64)]);
    assert_eq!(plan[H - 1], plan[H - 2]);
    assert_eq!(s.first_control(0), [1.0, -1.0]);
    assert_eq!(
        s.first_control(7),
        [0.0, 0.0],
        "a block beyond capacity reads as zeros"
    );
}

/// Records every sample's controls (chunks in order, `LANES` a chunk) and scores the bowl with
/// a collision for each step whose first control is above `wall`.
struct Recorder {
    target: [f64; 2],
    wall: f64,
    samples: core::cell::RefCell<Vec<[[f64; 2]; H]>>,
}

impl Recorder {
    /// Cost and collisions of a recorded sample, as `step` scores them.
    fn score(&self, u: &[[f64; 2]; H]) -> (f64, u32) {
        let cost = u
            .iter()
            .map(|u| (u[0] - self.target[0]).powi(2) + (u[1] - self.target[1]).powi(2))
            .fold(0.0, |a, b| a + b);
        (cost, u.iter().filter(|u| u[0] > self.wall).count() as u32)
    }
}

impl Rollout<f64, 2, 1> for Recorder {
    type State = usize;
    fn check_input(&self) -> Result<(), SolveError> {
        Ok(())
    }
    fn initial(&self) -> usize {
        let mut samples = self.samples.borrow_mut();
        samples.extend([[[0.0; 2]; H]; LANES]);
        samples.len() - LANES
    }
    fn step(
        &self,
        t: usize,
        first: &mut usize,
        u: &[[[f64; LANES]; 2]; 1],
        scores: &mut LaneScores<f64>,
    ) {
        let mut samples = self.samples.borrow_mut();
        for l in 0..LANES {
            samples[*first + l][t] = [u[0][0][l], u[0][1][l]];
        }
        for (l, u) in samples[*first..*first + LANES].iter().enumerate() {
            let (d0, d1) = (u[t][0] - self.target[0], u[t][1] - self.target[1]);
            scores.cost[l] += d0 * d0 + d1 * d1;
            scores.collisions[l] += (u[t][0] > self.wall) as u32;
        }
    }
    fn terminal(&self, _first: &usize, _scores: &mut LaneScores<f64>) {}
}

#[test]
fn mppi_moves_the_plan_by_the_weighted_mean_of_every_sample() {
    // MPPI adds the samples at the best collision count in one pass, rescaling its sums as
    // better samples turn up, and regenerates those with more collisions that still carry
    // weight (a small penalty gives them some): the plan must move by the definition,
    // sum w (u - zeta) / sum w with w = exp(-dj / eta), over every sample.
    for (eta, penalty) in [(0.5, 0.3), (2.0, 1.0), (0.05, 1e10)] {
        let problem = Recorder {
            target: [1.0, -0.5],
            wall: 0.4,
            samples: Default::default(),
        };
        let mut config = SsConfig::new(M, H, 1, [0.5, 0.5]);
        config.shape = Shape::Mppi { eta };
        config.collision_penalty = penalty;
        config.alpha = 0.7;
        let mut s = Solver::<f64, 2, 1, H, M>::new(config).expect("valid");
        let start = [[0.1, 0.2], [0.2, 0.1], [0.3, 0.0], [0.4, -0.1], [0.5, -0.2]];
        s.plan_mut(0).copy_from_slice(&start);
        let status = s.solve(&problem, NoiseKey::new(5)).expect("finite input");

        let samples = problem.samples.take();
        assert_eq!(samples.len(), M, "each sample rolled out once");
        let scores: Vec<_> = samples.iter().map(|u| problem.score(u)).collect();
        let (best_c, best_n) = scores
            .iter()
            .map(|&(c, n)| (n, c))
            .min_by(|a, b| a.partial_cmp(b).unwrap())
            .map(|(n, c)| (c, n))
            .unwrap();
        assert_eq!(status.best_collisions, best_n);
        let (mut sum, mut weight_sum) = ([[0.0f64; 2]; H], 0.0);
        let mut heavier = 0;
        for (u, &(c, n)) in samples.iter().zip(&scores) {
            let dj = f64::from(n - best_n) * penalty + (c - best_c).max(0.0);
            let w = (-dj / eta).exp();
            weight_sum += w;
            heavier += (n > best_n && w > 1e-3) as u32;
            for t in 0..H {
                for j in 0..2 {
                    sum[t][j] += w * (u[t][j] - start[t][j]);
                }
            }
        }
        if penalty < 1.0 {
            assert!(
                heavier > 10,
                "samples with more collisions weigh: {heavier}"
            );
        }
        for t in 0..H {
            for j in 0..2 {
                let expected = start[t][j] + 0.7 * sum[t][j] / weight_sum;
                let got = s.plan(0)[t][j];
                assert!(
                    (got - expected).abs() < 1e-9,
                    "eta {eta} penalty {penalty} t {t} j {j}: {got} vs {expected}"
                );
            }
        }
    }
}
