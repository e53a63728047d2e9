//! Soft interaction terms between agents: what a plan pays for coming near another agent and
//! for passing it on the wrong side.
//!
//! The paper's cost sees other agents only through the hard collision penalty. With bounded
//! speeds that makes symmetric encounters freeze (the freezing-robot problem): far from each
//! other no sample collides, so nothing rewards turning aside early, and once agents meet every
//! plan that moves on touches someone. Two smooth terms, added per step for every pair the
//! rollout checks (own plan against each copy, and against silent neighbours), fix the two
//! halves of that:
//!
//! - **proximity**: `w_p * c^2` with the closeness `c = max(0, 1 - d^2 / band^2)`, zero beyond
//!   `band` metres. Plans start to keep clear before contact, where a sidestep is still cheap.
//! - **rotation** (a passing convention): the relative position `r = other - own` of two agents
//!   that pass each other keeping right turns counter-clockwise; one that passes keeping left
//!   turns clockwise. Per step the angle swept is about `(r0 x r1) / |r1|^2`; a clockwise sweep
//!   pays `w_r * c * max(0, -(r0 x r1)) / max(|r1|^2, reach^2)`. The term is the same seen from
//!   either agent (both `r` and its change flip sign), so the two agree on the side, and a
//!   symmetric crowd (an antipodal swap) forms a counter-clockwise roundabout instead of a jam.
//!
//! Both weights zero (the default) leaves the paper's cost: the terms are then skipped, not
//! added as zeros, so results are bit-identical to a build without them.

use crate::cost::{agents_meet_lanes, Swept};
use crate::error::{require_non_negative, ConfigError};
use crate::scalar::Scalar;
use crate::ss::{LaneScores, LANES};

/// Refuses interaction options off the paper's method (`published` false) when dss-core is
/// built without its `interaction` feature; `field` names the options. The agent and the joint
/// planner then run the method as published.
pub(crate) fn require_feature(published: bool, field: &'static str) -> Result<(), ConfigError> {
    if !cfg!(feature = "interaction") && !published {
        return Err(ConfigError::OutOfRange {
            field,
            valid: "their defaults without dss-core's `interaction` feature",
        });
    }
    Ok(())
}

/// Weights and range of the interaction terms; [`Interaction::OFF`] is the paper's cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interaction<S> {
    /// Weight of the proximity term per step (cost units; compare with the stage cost).
    pub proximity: S,
    /// Weight of the clockwise-passing term per radian swept.
    pub rotation: S,
    /// Range of both terms in metres between agent centres (beyond it they are zero).
    pub band: S,
}

impl<S: Scalar> Interaction<S> {
    /// No interaction terms: the paper's cost.
    pub const OFF: Self = Self {
        proximity: S::ZERO,
        rotation: S::ZERO,
        band: S::ZERO,
    };

    /// Whether any term is on.
    #[inline(always)]
    pub fn is_on(&self) -> bool {
        (self.proximity > S::ZERO || self.rotation > S::ZERO) && self.band > S::ZERO
    }

    /// Checks that the weights and the band are finite and non-negative.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_non_negative("interaction.proximity", self.proximity)?;
        require_non_negative("interaction.rotation", self.rotation)?;
        require_non_negative("interaction.band", self.band)
    }

    /// The cost of one step for `L` pairs side by side: own positions `a0 -> a1`, the other's
    /// `b0 -> b1` (as `[coordinate][lane]`, planar terms: `z` is ignored), `reach` the contact
    /// distance (it bounds the rotation term's denominator away from zero). Out of line: the
    /// paper's method never calls it, and inlined into every rollout step it would cost the
    /// firmware its flash.
    #[inline(never)]
    pub fn step_lanes<const L: usize>(
        &self,
        (a0, a1): Swept<S, L>,
        (b0, b1): Swept<S, L>,
        reach: S,
    ) -> [S; L] {
        let inv_band_sq = S::ONE / (self.band * self.band);
        let floor = reach * reach;
        core::array::from_fn(|l| {
            let (r0x, r0y) = (b0[0][l] - a0[0][l], b0[1][l] - a0[1][l]);
            let (r1x, r1y) = (b1[0][l] - a1[0][l], b1[1][l] - a1[1][l]);
            let d_sq = r1x * r1x + r1y * r1y;
            let close = (S::ONE - d_sq * inv_band_sq).max(S::ZERO);
            let cross = r0x * r1y - r0y * r1x;
            let clockwise = (-cross).max(S::ZERO) / d_sq.max(floor);
            self.proximity * close * close + self.rotation * close * clockwise
        })
    }

    /// What one rollout step charges `scores` for the pair of motions `own` and `other`: a
    /// collision in each lane where they make contact ([`contact_lanes`]) and, when these terms
    /// are on (and the `interaction` feature), their cost ([`Interaction::step_lanes`]).
    #[inline(always)]
    pub(crate) fn add_pair_lanes(
        &self,
        escape_contacts: bool,
        own: Swept<S, LANES>,
        other: Swept<S, LANES>,
        reach: S,
        scores: &mut LaneScores<S>,
    ) {
        scores.add_collisions(&contact_lanes(escape_contacts, own, other, reach));
        if cfg!(feature = "interaction") && self.is_on() {
            scores.add_costs(&self.step_lanes(own, other, reach));
        }
    }
}

/// Whether two agents moving linearly over one step come closer than `reach` **while closing
/// in**, for `L` pairs side by side: the swept test of [`crate::cost::agents_meet`], except
/// that a pair already within `reach` that moves apart (or keeps its distance) does not count.
/// Once a pair is inside the planning reach (the safety margin, after a disturbance or a plan
/// the other did not follow) every sample of the plain test collides at every step, the penalty
/// no longer ranks anything, and the search can drive them further in; with this test only the
/// samples that close in pay, so the plan backs out. Out of line, like
/// [`Interaction::step_lanes`].
#[inline(never)]
pub fn closing_contact_lanes<S: Scalar, const L: usize>(
    (a0, a1): Swept<S, L>,
    (b0, b1): Swept<S, L>,
    reach: S,
) -> [bool; L] {
    // The swept test already requires closing in for a contact that starts outside; inside,
    // it counts every step. `meet & closing` keeps the first and drops the second.
    let meet = agents_meet_lanes((a0, a1), (b0, b1), reach);
    core::array::from_fn(|l| {
        let mut dv = S::ZERO;
        for k in 0..3 {
            let d = a0[k][l] - b0[k][l];
            let v = (a1[k][l] - b1[k][l]) - d;
            dv += d * v;
        }
        meet[l] & (dv < S::ZERO)
    })
}

/// The contact test of a rollout step: [`closing_contact_lanes`] if `escape_contacts` (and the
/// `interaction` feature is on), else the plain swept test of [`crate::cost::agents_meet`].
#[inline(always)]
pub(crate) fn contact_lanes<S: Scalar, const L: usize>(
    escape_contacts: bool,
    a: Swept<S, L>,
    b: Swept<S, L>,
    reach: S,
) -> [bool; L] {
    if cfg!(feature = "interaction") && escape_contacts {
        closing_contact_lanes(a, b, reach)
    } else {
        agents_meet_lanes(a, b, reach)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes(p: [f64; 2]) -> [[f64; 1]; 3] {
        [[p[0]], [p[1]], [0.0]]
    }

    fn cost(i: &Interaction<f64>, a0: [f64; 2], a1: [f64; 2], b0: [f64; 2], b1: [f64; 2]) -> f64 {
        i.step_lanes((&lanes(a0), &lanes(a1)), (&lanes(b0), &lanes(b1)), 0.25)[0]
    }

    const ROT: Interaction<f64> = Interaction {
        proximity: 0.0,
        rotation: 1.0,
        band: 1.0,
    };

    #[test]
    fn keeping_right_is_free_keeping_left_pays() {
        // Own agent moves +x, the other -x, 0.3 m apart laterally.
        // The other above (on own's left): both keep right, the relative position turns
        // counter-clockwise.
        let right = cost(&ROT, [-0.1, 0.0], [0.0, 0.0], [0.1, 0.3], [0.0, 0.3]);
        // The other below (on own's right): keeping left, clockwise.
        let left = cost(&ROT, [-0.1, 0.0], [0.0, 0.0], [0.1, -0.3], [0.0, -0.3]);
        assert_eq!(right, 0.0);
        assert!(left > 0.1, "{left}");
    }

    #[test]
    fn both_agents_see_the_same_cost() {
        let (a0, a1, b0, b1) = ([-0.1, 0.0], [0.0, 0.02], [0.1, -0.3], [0.02, -0.3]);
        let mine = cost(&ROT, a0, a1, b0, b1);
        let theirs = cost(&ROT, b0, b1, a0, a1);
        assert!((mine - theirs).abs() < 1e-12 && mine > 0.0);
    }

    #[test]
    fn contact_counts_only_while_closing_in() {
        let hit = |a0: [f64; 2], a1: [f64; 2], b: [f64; 2]| {
            closing_contact_lanes((&lanes(a0), &lanes(a1)), (&lanes(b), &lanes(b)), 0.25)[0]
        };
        // Inside the reach: moving closer counts, moving apart or sideways does not.
        assert!(hit([0.2, 0.0], [0.15, 0.0], [0.0, 0.0]));
        assert!(!hit([0.2, 0.0], [0.25, 0.0], [0.0, 0.0]));
        assert!(!hit([0.2, 0.0], [0.2, 0.05], [0.0, 0.0]));
        // From outside: entering counts, passing clear does not.
        assert!(hit([0.6, 0.0], [0.1, 0.0], [0.0, 0.0]));
        assert!(!hit([0.6, 0.3], [-0.6, 0.3], [0.0, 0.0]));
        assert!(hit([0.6, 0.2], [-0.6, 0.2], [0.0, 0.0]));
    }

    #[test]
    fn zero_beyond_the_band_and_growing_closer() {
        let prox = Interaction {
            proximity: 1.0,
            rotation: 0.0,
            band: 1.0,
        };
        let far = cost(&prox, [0.0, 0.0], [0.0, 0.0], [1.2, 0.0], [1.2, 0.0]);
        let mid = cost(&prox, [0.0, 0.0], [0.0, 0.0], [0.6, 0.0], [0.6, 0.0]);
        let near = cost(&prox, [0.0, 0.0], [0.0, 0.0], [0.3, 0.0], [0.3, 0.0]);
        assert_eq!(far, 0.0);
        assert!(0.0 < mid && mid < near);
        assert!(!Interaction::<f64>::OFF.is_on() && prox.is_on());
    }
}
