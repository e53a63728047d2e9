//! Neighbour selection by predicted closest approach (`Selection::Approach`): an agent left out
//! of the neighbourhood does not come within the radius while both follow their announced plans,
//! an agent that turns towards this one is selected again the next tick, an agent whose plan is
//! unknown counts as approaching, and without the `interaction` feature the option is refused.

mod common;

use common::{unicycle_cost, unicycle_ss};
#[cfg(feature = "interaction")]
use dss_core::Trajectory;
use dss_core::{Agent, AgentConfig, ConfigError, Selection, Unicycle};

const H: usize = 20;
const M: usize = 16;
/// Up to 8 neighbours: more candidates than `MAX_NEIGHBOURS` fit in discovery.
type Robot = Agent<f32, Unicycle, 3, 2, 0, 9, H, M>;
#[cfg(feature = "interaction")]
type Plan = Trajectory<f32, 3, 2, H>;

const MAX_NEIGHBOURS: usize = 3;
const RADIUS: f32 = 0.8;
const DT: f32 = 0.1;

fn config(selection: Selection<f32>) -> AgentConfig<f32, 2> {
    let mut config = AgentConfig::new(0, unicycle_ss(M, H, 1), DT);
    config.rounds = 1;
    config.neighbour_radius = 6.0;
    config.max_neighbours = MAX_NEIGHBOURS;
    config.selection = selection;
    // Five control ticks per planning step: tick 1 is in the same step as tick 0, so the plans
    // announced at tick 0 are compared unshifted.
    config.ticks_per_step = 5;
    config.seed = 3;
    config
}

#[cfg(feature = "interaction")]
fn robot(selection: Selection<f32>) -> Result<Robot, ConfigError> {
    Agent::new(Unicycle, unicycle_cost([2.0, 1.0]), config(selection))
}

/// A candidate: its state and the plan it announces, rolled out with the agent's model.
#[cfg(feature = "interaction")]
fn announce(x0: [f32; 3], controls: &[[f32; 2]]) -> Plan {
    Plan::rollout(&Unicycle, DT, &x0, controls)
}

/// Tick 0: hear every candidate's state, select, plan once, hear every announced global; then
/// tick 1: hear the states again and select. Returns the neighbourhood of tick 1.
#[cfg(feature = "interaction")]
fn select_after_announcing(a: &mut Robot, others: &[([f32; 3], Plan)]) -> Vec<u16> {
    let me = [0.0f32; 3];
    a.begin_tick(0, &me).unwrap();
    for (k, (x0, _)) in others.iter().enumerate() {
        a.hear_state(k as u16 + 1, x0).unwrap();
    }
    a.select_neighbours();
    a.local_update(0).unwrap();
    for (k, (_, plan)) in others.iter().enumerate() {
        a.hear_global(k as u16 + 1, plan).unwrap();
    }
    a.begin_tick(1, &me).unwrap();
    for (k, (x0, _)) in others.iter().enumerate() {
        a.hear_state(k as u16 + 1, x0).unwrap();
    }
    a.select_neighbours();
    a.neighbours().collect()
}

/// Closest approach between the agent's own trajectory and a candidate's, found by sampling
/// each step densely (independent of the selection's closed form).
#[cfg(feature = "interaction")]
fn sampled_approach(own_x0: [f32; 3], own: &Plan, x0: [f32; 3], other: &Plan) -> f32 {
    let point = |x0: [f32; 3], p: &Plan, t: usize| if t == 0 { x0 } else { p.x[t - 1] };
    let mut best = f32::INFINITY;
    for t in 0..H {
        let (a0, a1) = (point(own_x0, own, t), point(own_x0, own, t + 1));
        let (b0, b1) = (point(x0, other, t), point(x0, other, t + 1));
        for s in 0..=64 {
            let s = s as f32 / 64.0;
            let dx = (a0[0] + s * (a1[0] - a0[0])) - (b0[0] + s * (b1[0] - b0[0]));
            let dy = (a0[1] + s * (a1[1] - a0[1])) - (b0[1] + s * (b1[1] - b0[1]));
            best = best.min((dx * dx + dy * dy).sqrt());
        }
    }
    best
}

#[cfg(feature = "interaction")]
mod with_the_feature {
    use super::*;
    use proptest::prelude::*;

    fn candidate() -> impl Strategy<Value = ([f32; 3], Vec<[f32; 2]>)> {
        let x0 = (-4.0f32..4.0, -4.0f32..4.0, -3.2f32..3.2).prop_map(|(x, y, th)| [x, y, th]);
        let controls = prop::collection::vec((-1.5f32..1.5, -3.0f32..3.0), H)
            .prop_map(|v| v.into_iter().map(|(a, b)| [a, b]).collect());
        (x0, controls)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// Whoever is left out stays beyond the radius along the announced plans; whoever is
        /// selected comes within it; when some approaching agent is left out the neighbourhood
        /// is full of approaching agents that are at least as near now.
        #[test]
        fn left_out_agents_stay_beyond_the_radius(raw in prop::collection::vec(candidate(), 1..8)) {
            let others: Vec<([f32; 3], Plan)> =
                raw.iter().map(|(x0, u)| (*x0, announce(*x0, u))).collect();
            let mut a = robot(Selection::Approach { radius: RADIUS }).unwrap();
            let chosen = select_after_announcing(&mut a, &others);
            let own = a.own_trajectory();
            let approach: Vec<f32> = others
                .iter()
                .map(|(x0, plan)| sampled_approach([0.0; 3], &own, *x0, plan))
                .collect();
            let distance = |id: u16| {
                let x = others[id as usize - 1].0;
                x[0].hypot(x[1])
            };
            prop_assert!(chosen.len() <= MAX_NEIGHBOURS);
            for (k, d) in approach.iter().enumerate() {
                let id = k as u16 + 1;
                if chosen.contains(&id) {
                    prop_assert!(*d < RADIUS + 1e-3, "agent {id} selected at {d} m");
                } else if *d < RADIUS - 1e-3 {
                    prop_assert_eq!(chosen.len(), MAX_NEIGHBOURS, "agent {} left out at {} m", id, d);
                    for c in &chosen {
                        prop_assert!(distance(*c) <= distance(id));
                    }
                }
            }
        }
    }

    /// Straight at constant speed and turn rate for the horizon.
    fn steady(v: f32, w: f32) -> Vec<[f32; 2]> {
        vec![[v, w]; H]
    }

    #[test]
    fn an_agent_that_turns_towards_us_is_selected_the_next_tick() {
        // 1.5 m east, facing east and driving away: never within the radius.
        let x0 = [1.5, 0.0, 0.0];
        let away = vec![(x0, announce(x0, &steady(1.0, 0.0)))];
        let mut a = robot(Selection::Approach { radius: RADIUS }).unwrap();
        assert_eq!(select_after_announcing(&mut a, &away), Vec::<u16>::new());
        // It announces a plan that reverses towards the origin: selected at the next tick.
        a.local_update(0).unwrap();
        a.hear_global(1, &announce(x0, &steady(-1.0, 0.0))).unwrap();
        a.begin_tick(2, &[0.0; 3]).unwrap();
        a.hear_state(1, &x0).unwrap();
        a.select_neighbours();
        assert_eq!(a.neighbours().collect::<Vec<_>>(), vec![1]);
    }

    /// The own agent drives from the origin to (2, 0); agent 1 stands in the way at (1, 0)
    /// and announces that it stays; `fake` more agents (forged states, say) stand nearer, off
    /// the path, and announce nothing. Returns the planned closest approach to agent 1 after
    /// two ticks of planning with room for `max_neighbours`, and the neighbourhood.
    fn approach_to_the_agent_in_the_way(
        selection: Selection<f32>,
        max_neighbours: usize,
        fake: &[[f32; 3]],
    ) -> (f32, Vec<u16>) {
        type Wide = Agent<f32, Unicycle, 3, 2, 0, 9, H, 512>;
        let mut config = config(selection);
        config.max_neighbours = max_neighbours;
        config.ss = unicycle_ss(512, H, 4);
        let mut cost = unicycle_cost([2.0, 0.0]);
        cost.agent_radius = 0.1;
        let mut a = Wide::new(Unicycle, cost, config).unwrap();
        let x0 = [1.0, 0.0, 0.0];
        let stays = announce(x0, &steady(0.0, 0.0));
        for tick in 0..2 {
            a.begin_tick(tick, &[0.0; 3]).unwrap();
            a.hear_state(1, &x0).unwrap();
            for (k, f) in fake.iter().enumerate() {
                a.hear_state(k as u16 + 2, f).unwrap();
            }
            a.select_neighbours();
            for round in 0..4 {
                a.local_update(round).unwrap();
            }
            a.hear_global(1, &stays).unwrap();
        }
        let own = a.own_trajectory();
        let chosen = a.neighbours().collect();
        (sampled_approach([0.0; 3], &own, x0, &stays), chosen)
    }

    /// With room for no neighbour, agent 1 in the way is not negotiated with under either
    /// selection, and both keep the plan clear of it: approach selection as an approaching
    /// agent beyond the cap, nearest selection as a candidate that did not fit.
    #[test]
    fn an_agent_beyond_the_cap_is_avoided_along_its_plan() {
        let reach = 0.1 + 0.1 + 0.05;
        for selection in [Selection::Nearest, Selection::Approach { radius: RADIUS }] {
            let (approach, chosen) = approach_to_the_agent_in_the_way(selection, 0, &[]);
            assert_eq!(chosen, Vec::<u16>::new());
            assert!(approach >= reach, "{selection:?}: {approach} m");
        }
    }

    /// Nearest selection, room for one neighbour: a fake neighbour planted 0.4 m beside the
    /// agent pushes agent 1 (1 m ahead, in the way) out of the neighbourhood; agent 1 is
    /// still kept clear of, as an obstacle along its announced plan.
    #[test]
    fn a_neighbour_pushed_out_by_a_nearer_one_is_still_avoided() {
        let reach = 0.1 + 0.1 + 0.05;
        let fake = [[0.0, 0.4, 0.0]];
        let (approach, chosen) = approach_to_the_agent_in_the_way(Selection::Nearest, 1, &fake);
        assert_eq!(chosen, vec![2]);
        assert!(approach >= reach, "{approach} m");
    }

    #[test]
    fn an_agent_whose_plan_is_unknown_counts_as_approaching() {
        let mut a = robot(Selection::Approach { radius: RADIUS }).unwrap();
        a.begin_tick(0, &[0.0; 3]).unwrap();
        a.hear_state(4, &[5.0, 0.0, 0.0]).unwrap();
        a.select_neighbours();
        assert_eq!(a.neighbours().collect::<Vec<_>>(), vec![4]);
    }

    #[test]
    fn the_nearest_are_kept_without_approach_selection() {
        let x0 = [1.5, 0.0, 0.0];
        let away = vec![(x0, announce(x0, &steady(1.0, 0.0)))];
        let mut a = robot(Selection::Nearest).unwrap();
        assert_eq!(select_after_announcing(&mut a, &away), vec![1]);
    }

    #[test]
    fn a_radius_that_is_not_positive_is_refused() {
        for radius in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                robot(Selection::Approach { radius }),
                Err(ConfigError::NotPositive {
                    field: "selection.radius"
                })
            ));
        }
    }
}

#[cfg(not(feature = "interaction"))]
#[test]
fn approach_selection_needs_the_interaction_feature() {
    let with = |selection| {
        let mut config = config(selection);
        config.ticks_per_step = 1;
        Robot::new(Unicycle, unicycle_cost([2.0, 1.0]), config)
    };
    assert!(with(Selection::Nearest).is_ok());
    assert!(matches!(
        with(Selection::Approach { radius: RADIUS }),
        Err(ConfigError::OutOfRange { .. })
    ));
}
