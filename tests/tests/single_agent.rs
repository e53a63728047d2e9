//! Single-agent MPC past an obstacle: every system, every shape function, fixed seeds.

use dss_core::Obstacle;
use dss_host::single::{run_single, ShapeKind, SingleSettings, System, GOAL_TOLERANCE};

fn check(system: System) {
    for kind in ShapeKind::ALL {
        for seed in [1, 2] {
            let settings = SingleSettings {
                seed,
                ..SingleSettings::default()
            };
            let outcome = run_single::<f32>(system, kind, &settings);
            assert_eq!(
                outcome.collisions,
                0,
                "{} {} seed {seed}: collided",
                system.name(),
                kind.name()
            );
            assert!(
                outcome.final_error < GOAL_TOLERANCE,
                "{} {} seed {seed}: ended {:.3} m from the goal",
                system.name(),
                kind.name(),
                outcome.final_error
            );
            assert_eq!(outcome.rejected_samples, 0);
        }
    }
}

#[test]
fn unicycle_reaches_the_goal_past_the_obstacle() {
    check(System::Unicycle);
}

#[test]
fn dubins_car_reaches_the_goal_past_the_obstacle() {
    check(System::Dubins);
}

#[test]
fn quadcopter_reaches_the_goal_past_the_obstacle() {
    check(System::Quadcopter);
}

#[test]
fn the_obstacle_blocks_the_straight_line() {
    // The straight path from start to goal passes through the obstacle, so arriving without a
    // collision means the planner went around it.
    let disc = Obstacle::Circle {
        center: [1.5f64, 0.05],
        radius: 0.4,
    };
    assert!(disc.swept_hit(&[0.0, 0.0, 0.0], &[3.0, 0.0, 0.0], 0.1));
    let cylinder = Obstacle::Cylinder {
        center: [1.5f64, 0.05],
        radius: 0.4,
        z_min: 0.0,
        z_max: 3.0,
    };
    assert!(cylinder.swept_hit(&[0.0, 0.0, 1.0], &[3.0, 0.0, 1.0], 0.1));
    // And the executed paths do leave the line: somewhere they are well off y = 0.
    let outcome = run_single::<f32>(
        System::Unicycle,
        ShapeKind::Tsallis,
        &SingleSettings::default(),
    );
    let widest = outcome
        .positions
        .iter()
        .map(|p| p[1].abs())
        .fold(0.0, f64::max);
    assert!(widest > 0.45, "widest lateral offset {widest}");
}

#[test]
fn f64_runs_succeed_too() {
    let outcome = run_single::<f64>(
        System::Dubins,
        ShapeKind::Tsallis,
        &SingleSettings::default(),
    );
    assert!(
        outcome.success(),
        "{:.3} m, {} collisions",
        outcome.final_error,
        outcome.collisions
    );
}
