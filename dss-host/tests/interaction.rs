//! Agents that get past each other: the canonical quick circle swap with the unicycle's method
//! settings (`plan_dt`, `avoid_globals`, `escape_contacts`; docs/interaction.md), and the
//! passing convention of the rotation term.

use dss_host::scenario::{InteractionSpec, Mode, Scenario};
use dss_host::swarm::{run, RunOptions};
use std::path::Path;

fn quick_circle() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/quick-circle-4.toml");
    Scenario::load(&path).expect("the shipped scenario is valid")
}

fn options(scn: &Scenario, mode: Mode, seed: u64) -> RunOptions {
    RunOptions {
        mode,
        optimizer: scn.optimizer,
        seed,
        threads: 2,
    }
}

#[test]
fn quick_circle_4_every_agent_arrives_without_collision_in_both_modes() {
    let scn = quick_circle();
    for mode in [Mode::Distributed, Mode::Centralized] {
        for seed in 1..=3 {
            let r = run(&scn, &options(&scn, mode, seed), &|_, _| {});
            let tag = format!("{} seed {seed}", mode.name());
            assert_eq!(r.completion_percent, 100.0, "{tag}: {:?}", r.per_agent);
            assert_eq!(r.inter_agent_collisions, 0, "{tag}");
            assert_eq!(r.obstacle_collisions, 0, "{tag}");
        }
    }
}

#[test]
fn no_agent_far_from_its_goal_stands_still_for_a_second() {
    let scn = quick_circle();
    let r = run(&scn, &options(&scn, Mode::Distributed, 1), &|_, _| {});
    let window = (1.0 / scn.dt).round() as usize;
    for (i, path) in r.trajectories.iter().enumerate() {
        let goal = &scn.agents[i].goal;
        let far = |p: &[f64; 3]| (p[0] - goal[0]).hypot(p[1] - goal[1]) > scn.goal_tolerance;
        for (t, w) in path.windows(window + 1).enumerate() {
            if !w.iter().all(far) {
                continue;
            }
            let moved: f64 = w
                .windows(2)
                .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
                .sum();
            assert!(
                moved > 0.02,
                "agent {i} stood still from tick {t} for 1 s, {moved:.4} m moved, far from its goal"
            );
        }
    }
}

#[test]
fn the_rotation_term_makes_a_head_on_pair_keep_right() {
    // Agents 0 and 2 of the quick circle: head-on along the x axis, 3 m apart.
    let mut scn = quick_circle();
    scn.agents = vec![scn.agents[0].clone(), scn.agents[2].clone()];
    scn.interaction = InteractionSpec {
        proximity: 0.0,
        rotation: 30.0,
        band: 2.0,
    };
    for seed in 1..=4 {
        let r = run(&scn, &options(&scn, Mode::Distributed, seed), &|_, _| {});
        assert_eq!(r.inter_agent_collisions, 0, "seed {seed}");
        // Agent 0 drives from x = +1.5 towards -x: keeping right, it passes the middle at y > 0.
        let middle = r.trajectories[0]
            .iter()
            .min_by(|a, b| a[0].abs().total_cmp(&b[0].abs()))
            .unwrap();
        assert!(middle[1] > 0.0, "seed {seed}: passed at {middle:?}");
    }
}
