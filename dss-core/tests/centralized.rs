//! The centralised planner `JointMpc`: its checks, the plan shift per planning step, and the
//! interaction options behind dss-core's `interaction` feature.

use dss_core::{
    ConfigError, ControlBounds, Interaction, JointMpc, NoiseKey, Shape, SolveError, SsConfig,
    TrackingCost, Unicycle,
};

const H: usize = 10;
const M: usize = 32;
type Pair = JointMpc<f32, Unicycle, 3, 2, 0, 2, H, M>;

fn cost(goal: [f32; 3]) -> TrackingCost<f32, 3, 2, 0> {
    TrackingCost::new(goal, [10.0, 10.0, 0.0], [0.1, 0.05], [2.0, 1.0, 0.0])
}

fn ss() -> SsConfig<f32, 2> {
    let mut ss = SsConfig::new(M, H, 2, [0.8, 0.8]);
    ss.shape = Shape::tsallis_default();
    ss.bounds = Some(ControlBounds::symmetric([1.5, 3.0]));
    ss
}

fn pair() -> Pair {
    let costs = [cost([2.0, 0.0, 0.0]), cost([0.0, 0.0, 0.0])];
    JointMpc::new(Unicycle, &costs, 0.1, 0.05, ss()).unwrap()
}

const STATES: [[f32; 3]; 2] = [[0.0, 0.0, 0.0], [2.0, 0.0, core::f32::consts::PI]];

fn plans(p: &Pair) -> [Vec<[f32; 2]>; 2] {
    [p.plan(0).to_vec(), p.plan(1).to_vec()]
}

#[test]
fn the_planner_checks_its_agents_and_states() {
    let none: [TrackingCost<f32, 3, 2, 0>; 0] = [];
    assert!(matches!(
        Pair::new(Unicycle, &none, 0.1, 0.05, ss()),
        Err(ConfigError::NotPositive { field: "agents" })
    ));
    let three: [_; 3] = core::array::from_fn(|_| cost([0.0; 3]));
    assert!(matches!(
        Pair::new(Unicycle, &three, 0.1, 0.05, ss()),
        Err(ConfigError::ExceedsCapacity {
            field: "agents",
            value: 3,
            capacity: 2
        })
    ));
    let costs: [_; 2] = core::array::from_fn(|_| cost([0.0; 3]));
    assert!(matches!(
        Pair::new(Unicycle, &costs, 0.0, 0.05, ss()),
        Err(ConfigError::NotPositive { field: "dt" })
    ));
    assert!(matches!(
        Pair::new(Unicycle, &costs, 0.1, -0.05, ss()),
        Err(ConfigError::Negative {
            field: "safety_margin"
        })
    ));
    let mut p = pair();
    assert_eq!(p.agents(), 2);
    assert!(matches!(
        p.solve(&STATES[..1], NoiseKey::new(1)),
        Err(SolveError::StateCount {
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        p.solve(&[[f32::NAN; 3], STATES[1]], NoiseKey::new(1)),
        Err(SolveError::NonFiniteInput)
    ));
}

#[test]
fn each_agent_reads_its_own_block() {
    let mut p = pair();
    p.solve(&STATES, NoiseKey::new(1)).unwrap();
    let [a, b] = plans(&p);
    assert_eq!(p.control(0), a[0]);
    assert_eq!(p.control(1), b[0]);
    // The agents face each other with goals in front: both plans drive forwards.
    assert!(a[0][0] > 0.0 && b[0][0] > 0.0, "{:?} {:?}", a[0], b[0]);
    assert_ne!(a, b);
    assert!(p.plan(2).is_empty());
    assert_eq!(p.control(2), [0.0; 2]);
}

#[test]
fn by_default_the_plans_shift_every_tick() {
    let mut p = pair();
    p.solve(&STATES, NoiseKey::new(1)).unwrap();
    let solved = plans(&p);
    p.end_tick(0);
    let shifted = plans(&p);
    for (s, before) in shifted.iter().zip(&solved) {
        assert_eq!(s[..H - 1], before[1..]);
    }
}

#[test]
fn zero_ticks_per_step_is_refused() {
    assert!(matches!(
        pair().with_planning_step(0),
        Err(ConfigError::NotPositive {
            field: "ticks_per_step"
        })
    ));
}

#[test]
fn the_paper_settings_are_always_taken() {
    let p = pair()
        .with_planning_step(1)
        .and_then(|p| p.with_interaction(Interaction::OFF, false));
    assert!(p.is_ok());
}

#[cfg(feature = "interaction")]
#[test]
fn the_plans_shift_once_per_planning_step() {
    let mut p = pair().with_planning_step(3).unwrap();
    p.solve(&STATES, NoiseKey::new(1)).unwrap();
    let solved = plans(&p);
    // Ticks 0 and 1 end inside the first planning step: no shift.
    p.end_tick(0);
    assert_eq!(plans(&p), solved);
    p.end_tick(1);
    assert_eq!(plans(&p), solved);
    // Tick 2 completes it: the plans move up by one.
    p.end_tick(2);
    for (s, before) in plans(&p).iter().zip(&solved) {
        assert_eq!(s[..H - 1], before[1..]);
    }
}

#[cfg(feature = "interaction")]
#[test]
fn the_interaction_options_change_the_plans() {
    let terms = Interaction {
        proximity: 50.0,
        rotation: 50.0,
        band: 1.5,
    };
    let mut plain = pair();
    let mut soft = pair().with_interaction(terms, true).unwrap();
    plain.solve(&STATES, NoiseKey::new(1)).unwrap();
    soft.solve(&STATES, NoiseKey::new(1)).unwrap();
    assert_ne!(plans(&plain), plans(&soft));
}

#[cfg(not(feature = "interaction"))]
#[test]
fn without_the_feature_the_interaction_options_are_refused() {
    let refused = |r: Result<Pair, ConfigError>| matches!(r, Err(ConfigError::OutOfRange { .. }));
    assert!(refused(pair().with_planning_step(2)));
    assert!(refused(pair().with_interaction(Interaction::OFF, true)));
    let terms = Interaction {
        proximity: 1.0,
        rotation: 0.0,
        band: 1.0,
    };
    assert!(refused(pair().with_interaction(terms, false)));
}
