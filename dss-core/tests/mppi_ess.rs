//! MPPI with its temperature set by an effective sample size (`Shape::MppiEss`, feature
//! `interaction`): one setting for every cost scale, where a fixed temperature is not.

mod common;

use common::{plan_error, PerStep};
use dss_core::{NoiseKey, Shape, Solver, SsConfig};

const H: usize = 5;
const M: usize = 512;

/// Cost `scale * sum_t |u_t - target|^2`, one collision per step where `u_0 > wall`.
struct Bowl {
    target: [f64; 2],
    scale: f64,
    wall: f64,
}

impl Bowl {
    /// The bowl as a rollout.
    fn rollout(&self) -> PerStep<impl Fn([f64; 2]) -> (f64, u32) + '_> {
        PerStep(|u: [f64; 2]| {
            let (d0, d1) = (u[0] - self.target[0], u[1] - self.target[1]);
            (self.scale * (d0 * d0 + d1 * d1), (u[0] > self.wall) as u32)
        })
    }
}

fn solve(shape: Shape<f64>, bowl: &Bowl, iterations: usize) -> Solver<f64, 2, 1, H, M> {
    let mut config = SsConfig::new(M, H, iterations, [0.5, 0.5]);
    config.shape = shape;
    config.alpha = 0.2;
    let mut s = Solver::new(config).expect("valid");
    s.solve(&bowl.rollout(), NoiseKey::new(3)).expect("finite");
    s
}

#[test]
fn one_effective_size_converges_at_every_cost_scale() {
    let target = [1.3, -0.7];
    for scale in [1e-3, 1.0, 1e3, 1e6] {
        let bowl = Bowl {
            target,
            scale,
            wall: f64::INFINITY,
        };
        let s = solve(Shape::MppiEss { ess: 0.05 }, &bowl, 150);
        let error = plan_error(&s, target);
        assert!(error < 0.06, "scale {scale}: max control error {error}");
    }
}

#[test]
fn the_plan_does_not_depend_on_the_cost_unit() {
    // The same costs in other units weigh the same samples: the plans agree to rounding,
    // which a fixed temperature cannot do.
    let bowl = |scale| Bowl {
        target: [1.3, -0.7],
        scale,
        wall: f64::INFINITY,
    };
    let unit = solve(Shape::MppiEss { ess: 0.05 }, &bowl(1.0), 3);
    let kilo = solve(Shape::MppiEss { ess: 0.05 }, &bowl(1e3), 3);
    let gap = |a: &Solver<f64, 2, 1, H, M>, b: &Solver<f64, 2, 1, H, M>| {
        a.plan(0)
            .iter()
            .zip(b.plan(0))
            .flat_map(|(x, y)| [(x[0] - y[0]).abs(), (x[1] - y[1]).abs()])
            .fold(0.0, f64::max)
    };
    assert!(gap(&unit, &kilo) < 1e-3, "{}", gap(&unit, &kilo));
    let fixed = |b| solve(Shape::Mppi { eta: 1.0 }, b, 3);
    assert!(gap(&fixed(&bowl(1.0)), &fixed(&bowl(1e3))) > 0.05);
}

#[test]
fn samples_in_collision_weigh_nothing() {
    // The bowl's minimum (u_0 = 1.3) lies beyond a wall at u_0 = 0.2: the plan stays short of
    // it, whatever the temperature the candidates set.
    let bowl = Bowl {
        target: [1.3, -0.7],
        scale: 1.0,
        wall: 0.2,
    };
    let mut config = SsConfig::new(M, H, 40, [0.3, 0.3]);
    config.shape = Shape::MppiEss { ess: 0.5 };
    let mut s = Solver::<f64, 2, 1, H, M>::new(config).expect("valid");
    s.reset([-0.5, 0.0]);
    let status = s.solve(&bowl.rollout(), NoiseKey::new(1)).expect("finite");
    assert_eq!(status.best_collisions, 0);
    assert!(status.weighted_samples > 0);
    for u in s.plan(0) {
        assert!(u[0] <= 0.2, "{u:?}");
    }
}

#[test]
fn its_kind_is_mppi_and_its_parameter_is_checked() {
    assert_eq!(
        Shape::MppiEss { ess: 0.1f32 }.kind(),
        dss_core::ShapeKind::Mppi
    );
    let mut config = SsConfig::<f32, 2>::new(64, H, 1, [0.5, 0.5]);
    config.shape = Shape::MppiEss { ess: f32::NAN };
    assert!(Solver::<f32, 2, 1, H, 64>::new(config).is_err());
}
