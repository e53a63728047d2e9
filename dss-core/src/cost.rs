//! Trajectory cost, obstacles and continuous collision checks.
//!
//! The tracking cost is the paper's quadratic form around a reference state,
//! `sum_t [(x_t - x_ref)' Q (x_t - x_ref) + (u_t - u_ref)' R (u_t - u_ref)] + (x_H - x_ref)' Qf (x_H - x_ref)`
//! with diagonal `Q`, `Qf`, `R` (`u_ref` is zero in the paper; a quadcopter may centre `R` on the
//! hover thrust). Collisions are **counted**, not added: a step whose swept segment (from the
//! position before to the position after the step) comes closer to an obstacle than the obstacle
//! radius plus the agent radius is one collision per obstacle. The stochastic search ranks
//! samples by `cost + penalty * collisions` without ever forming that sum in a narrow number
//! type (see [`crate::ss`]), so a `1e10` penalty neither swamps the cost in `f32` nor overflows a
//! fixed-point type. Checking the swept segment instead of the sampled instants catches agents
//! that jump through an obstacle between two steps.

use crate::error::{require_non_negative, require_positive, ConfigError};
use crate::scalar::Scalar;
use heapless::Vec;

/// A static obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obstacle<S> {
    /// A disc in the plane (for planar robots; `z` is ignored).
    Circle {
        /// Centre `[x, y]` in metres.
        center: [S; 2],
        /// Radius in metres.
        radius: S,
    },
    /// A vertical cylinder from `z_min` to `z_max` (for flying robots).
    Cylinder {
        /// Axis position `[x, y]` in metres.
        center: [S; 2],
        /// Radius in metres.
        radius: S,
        /// Bottom of the cylinder in metres.
        z_min: S,
        /// Top of the cylinder in metres.
        z_max: S,
    },
}

impl<S: Scalar> Obstacle<S> {
    /// Whether a ball of radius `agent_radius` moving in a straight line from `p0` to `p1`
    /// touches the obstacle at any point of the motion.
    pub fn swept_hit(&self, p0: &[S; 3], p1: &[S; 3], agent_radius: S) -> bool {
        match *self {
            Obstacle::Circle { center, radius } => segment_enters_ball(
                &[p0[0], p0[1]],
                &[p1[0], p1[1]],
                &center,
                radius + agent_radius,
            ),
            Obstacle::Cylinder {
                center,
                radius,
                z_min,
                z_max,
            } => swept_hits_cylinder(
                p0,
                p1,
                center,
                radius + agent_radius,
                z_min - agent_radius,
                z_max + agent_radius,
            ),
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let (center, radius, z) = match *self {
            Obstacle::Circle { center, radius } => (center, radius, None),
            Obstacle::Cylinder {
                center,
                radius,
                z_min,
                z_max,
            } => (center, radius, Some((z_min, z_max))),
        };
        if !center[0].is_finite() || !center[1].is_finite() {
            return Err(ConfigError::NonFinite {
                field: "obstacle.center",
            });
        }
        require_positive("obstacle.radius", radius)?;
        if let Some((lo, hi)) = z {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(ConfigError::NonFinite {
                    field: "obstacle.z",
                });
            }
            if lo > hi {
                return Err(ConfigError::EmptyRange {
                    field: "obstacle.z",
                });
            }
        }
        Ok(())
    }
}

/// Squared distance between the point `c` and the segment `p0 -> p1`: the closest approach of
/// a point moving linearly from `p0` to `p1` (also used with relative positions for two moving
/// agents, whose relative motion over one step is linear too).
#[inline]
pub fn closest_approach_sq<S: Scalar, const D: usize>(p0: &[S; D], p1: &[S; D], c: &[S; D]) -> S {
    let mut dv = S::ZERO;
    let mut vv = S::ZERO;
    for k in 0..D {
        let d = p0[k] - c[k];
        let v = p1[k] - p0[k];
        dv += d * v;
        vv += v * v;
    }
    let s = if vv > S::ZERO {
        (-dv / vv).clamp_to(S::ZERO, S::ONE)
    } else {
        S::ZERO
    };
    let mut dist = S::ZERO;
    for k in 0..D {
        let e = p0[k] - c[k] + s * (p1[k] - p0[k]);
        dist += e * e;
    }
    dist
}

/// Whether the segment `p0 -> p1` comes closer than `reach` to `c`: the same test as
/// `closest_approach_sq(p0, p1, c) < reach^2`, without a division (this is the inner loop of
/// every rollout step, and a division is slow in floats and fragile in fixed point).
#[inline]
pub fn segment_enters_ball<S: Scalar, const D: usize>(
    p0: &[S; D],
    p1: &[S; D],
    c: &[S; D],
    reach: S,
) -> bool {
    let (mut dd, mut dv, mut vv) = (S::ZERO, S::ZERO, S::ZERO);
    for k in 0..D {
        let d = p0[k] - c[k];
        let v = p1[k] - p0[k];
        dd += d * d;
        dv += d * v;
        vv += v * v;
    }
    let outside = dd - reach * reach;
    // Evaluated without branches (`&`, `|` on booleans), so that it vectorises across lanes:
    // inside at the start; or moving closer (dv < 0) and either the closest point is the end
    // (-dv >= vv: |d + v|^2 < reach^2) or it is interior (|d|^2 - dv^2 / vv < reach^2,
    // multiplied through by vv > 0).
    let starts_inside = outside < S::ZERO;
    let approaching = dv < S::ZERO;
    let end_closest = -dv >= vv;
    let end_inside = outside + dv + dv + vv < S::ZERO;
    let interior_inside = outside * vv < dv * dv;
    starts_inside | (approaching & ((end_closest & end_inside) | (!end_closest & interior_inside)))
}

/// The planar box that holds the motion of `L` robots over one step (every lane's straight
/// segment from `p0` to `p1`): a chunk of samples far from an obstacle or another robot skips
/// the per-lane swept tests, which cannot find a hit there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LaneBox<S> {
    /// Least `x`, `y` over the lanes and both ends.
    pub(crate) lo: [S; 2],
    /// Greatest `x`, `y` over the lanes and both ends.
    pub(crate) hi: [S; 2],
}

impl<S: Scalar> LaneBox<S> {
    /// The box of every lane's segment `p0 -> p1` (positions as `[coordinate][lane]`). A NaN
    /// lane may be left out: its swept tests find no hit anyway.
    #[inline(always)]
    pub(crate) fn of_motion<const L: usize>(p0: &[[S; L]; 3], p1: &[[S; L]; 3]) -> Self {
        let bound = |k: usize| {
            let mut lo = [S::ZERO; L];
            let mut hi = [S::ZERO; L];
            for l in 0..L {
                lo[l] = p0[k][l].min(p1[k][l]);
                hi[l] = p0[k][l].max(p1[k][l]);
            }
            // A plain fold: LLVM turned an explicit halving tree into more shuffles than this.
            let (mut l0, mut h0) = (lo[0], hi[0]);
            for l in 1..L {
                l0 = l0.min(lo[l]);
                h0 = h0.max(hi[l]);
            }
            (l0, h0)
        };
        let (x, y) = (bound(0), bound(1));
        Self {
            lo: [x.0, y.0],
            hi: [x.1, y.1],
        }
    }

    /// Whether the box is farther than `reach` from `c` along `x` or `y`, with a margin of a
    /// quarter of `reach` plus 1 cm, far beyond the rounding of the swept tests (also in fixed
    /// point), so that skipping them never drops a hit they would find. Unordered values
    /// (NaN) give `false`.
    #[inline(always)]
    pub(crate) fn clear_of(&self, c: &[S; 2], reach: S) -> bool {
        let gap = reach + reach * S::from_f64(0.25) + S::from_f64(0.01);
        (self.lo[0] - c[0] > gap)
            | (c[0] - self.hi[0] > gap)
            | (self.lo[1] - c[1] > gap)
            | (c[1] - self.hi[1] > gap)
    }
}

/// The centre distance below which two agents of radii `a` and `b` count as colliding: both
/// radii plus the clearance `safety_margin` a planner keeps on top of them.
#[inline]
pub(crate) fn collision_reach<S: Scalar>(a: S, b: S, safety_margin: S) -> S {
    a + b + safety_margin
}

/// Whether two agents moving linearly over one step, `a0 -> a1` and `b0 -> b1`, come closer than
/// `reach` at any instant of it: their relative motion is linear too, so this is
/// [`segment_enters_ball`] on the relative positions.
#[inline]
pub fn agents_meet<S: Scalar>(
    a0: &[S; 3],
    a1: &[S; 3],
    b0: &[S; 3],
    b1: &[S; 3],
    reach: S,
) -> bool {
    let rel0 = [a0[0] - b0[0], a0[1] - b0[1], a0[2] - b0[2]];
    let rel1 = [a1[0] - b1[0], a1[1] - b1[1], a1[2] - b1[2]];
    segment_enters_ball(&rel0, &rel1, &[S::ZERO; 3], reach)
}

/// One agent's linear motion over a step for `L` lanes side by side: its positions at the
/// start and at the end, each as `[coordinate][lane]`.
pub type Swept<'a, S, const L: usize> = (&'a [[S; L]; 3], &'a [[S; L]; 3]);

/// [`agents_meet`] for `L` pairs side by side: `a0 -> a1` and `b0 -> b1`.
#[inline(always)]
pub(crate) fn agents_meet_lanes<S: Scalar, const L: usize>(
    (a0, a1): Swept<S, L>,
    (b0, b1): Swept<S, L>,
    reach: S,
) -> [bool; L] {
    let lane = |p: &[[S; L]; 3], l: usize| [p[0][l], p[1][l], p[2][l]];
    core::array::from_fn(|l| {
        agents_meet(
            &lane(a0, l),
            &lane(a1, l),
            &lane(b0, l),
            &lane(b1, l),
            reach,
        )
    })
}

/// Whether the segment `p0 -> p1` passes inside the vertical cylinder of radius `reach` about
/// `center` between heights `z_lo` and `z_hi`: the part of the segment inside the infinite
/// cylinder is found from a quadratic in the segment parameter, then its height range is
/// compared with `[z_lo, z_hi]`.
fn swept_hits_cylinder<S: Scalar>(
    p0: &[S; 3],
    p1: &[S; 3],
    center: [S; 2],
    reach: S,
    z_lo: S,
    z_hi: S,
) -> bool {
    let (ax, ay) = (p0[0] - center[0], p0[1] - center[1]);
    let (vx, vy) = (p1[0] - p0[0], p1[1] - p0[1]);
    let a = vx * vx + vy * vy;
    let b = ax * vx + ay * vy; // half the linear coefficient
    let c = ax * ax + ay * ay - reach * reach;
    let (s_in, s_out) = if a > S::ZERO {
        let disc = b * b - a * c;
        if disc <= S::ZERO || !disc.is_finite() {
            return false;
        }
        let root = disc.sqrt();
        let lo = ((-b - root) / a).max(S::ZERO);
        let hi = ((-b + root) / a).min(S::ONE);
        if lo > hi {
            return false;
        }
        (lo, hi)
    } else if c < S::ZERO {
        (S::ZERO, S::ONE)
    } else {
        return false;
    };
    let z_in = p0[2] + s_in * (p1[2] - p0[2]);
    let z_out = p0[2] + s_out * (p1[2] - p0[2]);
    z_in.min(z_out) <= z_hi && z_in.max(z_out) >= z_lo
}

/// Box bounds on the controls, applied to every sample before it is rolled out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlBounds<S, const NU: usize> {
    /// Lower bound per control.
    pub lower: [S; NU],
    /// Upper bound per control.
    pub upper: [S; NU],
}

impl<S: Scalar, const NU: usize> ControlBounds<S, NU> {
    /// Symmetric bounds `[-limit, limit]`.
    pub fn symmetric(limit: [S; NU]) -> Self {
        Self {
            lower: limit.map(|l| -l),
            upper: limit,
        }
    }

    /// Checks that every bound is finite and `lower <= upper`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (lo, hi) in self.lower.iter().zip(self.upper.iter()) {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(ConfigError::NonFinite { field: "bounds" });
            }
            if lo > hi {
                return Err(ConfigError::EmptyRange { field: "bounds" });
            }
        }
        Ok(())
    }

    /// `u` limited to the box.
    #[inline]
    pub fn clamp(&self, u: &mut [S; NU]) {
        for ((v, lo), hi) in u.iter_mut().zip(self.lower.iter()).zip(self.upper.iter()) {
            *v = v.clamp_to(*lo, *hi);
        }
    }
}

/// Quadratic tracking cost with obstacles, holding at most `NO` obstacles.
#[derive(Clone, Debug)]
pub struct TrackingCost<S, const NX: usize, const NU: usize, const NO: usize> {
    /// Diagonal of the running state weight `Q`.
    pub q: [S; NX],
    /// Diagonal of the terminal state weight `Qf`.
    pub qf: [S; NX],
    /// Diagonal of the control weight `R`.
    pub r: [S; NU],
    /// Reference (goal) state.
    pub x_ref: [S; NX],
    /// Reference control (zero in the paper).
    pub u_ref: [S; NU],
    /// Radius of the robot in metres, for its collision checks with obstacles and, in an
    /// [`Agent`](crate::Agent) or a [`JointMpc`](crate::JointMpc), with the other robots.
    pub agent_radius: S,
    obstacles: Vec<Obstacle<S>, NO>,
}

impl<S: Scalar, const NX: usize, const NU: usize, const NO: usize> TrackingCost<S, NX, NU, NO> {
    /// A cost with the given weights and goal, zero reference control, zero agent radius and no
    /// obstacles.
    pub const fn new(q: [S; NX], qf: [S; NX], r: [S; NU], x_ref: [S; NX]) -> Self {
        Self {
            q,
            qf,
            r,
            x_ref,
            u_ref: [S::ZERO; NU],
            agent_radius: S::ZERO,
            obstacles: Vec::new(),
        }
    }

    /// Adds an obstacle; a full list hands it back.
    pub fn add_obstacle(&mut self, obstacle: Obstacle<S>) -> Result<(), Obstacle<S>> {
        self.obstacles.push(obstacle)
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle<S>] {
        &self.obstacles
    }

    /// Checks that weights are finite and non-negative, references finite, the radius finite
    /// and non-negative, and every obstacle well formed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let weights_ok = |w: &[S]| w.iter().all(|v| v.is_finite() && *v >= S::ZERO);
        if !weights_ok(&self.q) {
            return Err(ConfigError::Negative { field: "q" });
        }
        if !weights_ok(&self.qf) {
            return Err(ConfigError::Negative { field: "qf" });
        }
        if !weights_ok(&self.r) {
            return Err(ConfigError::Negative { field: "r" });
        }
        if !self.x_ref.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NonFinite { field: "x_ref" });
        }
        if !self.u_ref.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NonFinite { field: "u_ref" });
        }
        require_non_negative("agent_radius", self.agent_radius)?;
        self.obstacles.iter().try_for_each(Obstacle::validate)
    }

    /// Running cost of reaching `x_next` with control `u`.
    #[inline]
    pub fn stage(&self, x_next: &[S; NX], u: &[S; NU]) -> S {
        let [c] = self.stage_lanes(&x_next.map(|v| [v]), &u.map(|v| [v]));
        c
    }

    /// Terminal cost of the last state.
    #[inline]
    pub fn terminal(&self, x: &[S; NX]) -> S {
        let [c] = self.terminal_lanes(&x.map(|v| [v]));
        c
    }

    /// [`TrackingCost::stage`] for `L` robots side by side.
    #[inline(always)]
    pub fn stage_lanes<const L: usize>(&self, x_next: &[[S; L]; NX], u: &[[S; L]; NU]) -> [S; L] {
        let mut cost = weighted_sq_lanes(&self.q, x_next, &self.x_ref);
        let control = weighted_sq_lanes(&self.r, u, &self.u_ref);
        for l in 0..L {
            cost[l] += control[l];
        }
        cost
    }

    /// [`TrackingCost::terminal`] for `L` robots side by side.
    #[inline(always)]
    pub fn terminal_lanes<const L: usize>(&self, x: &[[S; L]; NX]) -> [S; L] {
        weighted_sq_lanes(&self.qf, x, &self.x_ref)
    }

    /// [`TrackingCost::obstacle_hits`] for `L` robots side by side, added to `hits`.
    #[inline(always)]
    pub fn add_obstacle_hits_lanes<const L: usize>(
        &self,
        p0: &[[S; L]; 3],
        p1: &[[S; L]; 3],
        hits: &mut [u32; L],
    ) {
        // Most obstacles of a field are far from every lane of a chunk: one test of the box
        // skips them. The box costs about the swept tests against one obstacle, so it is only
        // drawn for fields of more than two (one nearby obstacle: 9 % more instructions), and
        // only with the `host` feature, like the 16 lanes: skipping changes no result, and the
        // firmware keeps its flash (the reference Cortex-M4F build is 64 KiB to the byte).
        let motion = (cfg!(feature = "host") && self.obstacles.len() > 2)
            .then(|| LaneBox::of_motion(p0, p1));
        for obstacle in self.obstacles.iter() {
            let (center, radius) = match *obstacle {
                Obstacle::Circle { center, radius } | Obstacle::Cylinder { center, radius, .. } => {
                    (center, radius)
                }
            };
            if motion.is_some_and(|m| m.clear_of(&center, radius + self.agent_radius)) {
                continue;
            }
            for l in 0..L {
                let a = [p0[0][l], p0[1][l], p0[2][l]];
                let b = [p1[0][l], p1[1][l], p1[2][l]];
                hits[l] =
                    hits[l].saturating_add(obstacle.swept_hit(&a, &b, self.agent_radius) as u32);
            }
        }
    }

    /// Number of obstacles touched by the motion from `p0` to `p1`.
    #[inline]
    pub fn obstacle_hits(&self, p0: &[S; 3], p1: &[S; 3]) -> u32 {
        self.obstacles
            .iter()
            .filter(|o| o.swept_hit(p0, p1, self.agent_radius))
            .count() as u32
    }
}

/// `sum_k w_k (a_k - b_k)^2` per lane. Every component enters the sum (a zero weight still
/// multiplies), so a non-finite state always shows up as a non-finite cost.
#[inline(always)]
fn weighted_sq_lanes<S: Scalar, const N: usize, const L: usize>(
    w: &[S; N],
    a: &[[S; L]; N],
    b: &[S; N],
) -> [S; L] {
    let mut sum = [S::ZERO; L];
    for k in 0..N {
        for l in 0..L {
            let d = a[k][l] - b[k];
            sum[l] += w[k] * d * d;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_approach_of_a_passing_segment() {
        // Passing at distance 0.5 from the origin, both ends far away.
        let d = closest_approach_sq(&[-3.0f64, 0.5], &[3.0, 0.5], &[0.0, 0.0]);
        assert!((d - 0.25).abs() < 1e-12);
        // Beyond the end: the end point is the closest.
        let d = closest_approach_sq(&[1.0f64, 0.0], &[2.0, 0.0], &[0.0, 0.0]);
        assert!((d - 1.0).abs() < 1e-12);
        // Zero-length segment.
        let d = closest_approach_sq(&[0.0f64, 2.0], &[0.0, 2.0], &[0.0, 0.0]);
        assert!((d - 4.0).abs() < 1e-12);
    }

    #[test]
    fn division_free_test_agrees_with_the_distance() {
        // A grid of segments around a disc: both tests must agree everywhere.
        let c = [0.3f64, -0.2];
        let reach = 0.5;
        let mut cases = 0;
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..6 {
                    let p0 = [-1.5 + 0.27 * i as f64, -1.4 + 0.25 * j as f64];
                    let angle = k as f64;
                    let len = 0.1 + 0.4 * (k % 3) as f64;
                    let p1 = [p0[0] + len * angle.cos(), p0[1] + len * angle.sin()];
                    let by_distance = closest_approach_sq(&p0, &p1, &c) < reach * reach;
                    assert_eq!(
                        segment_enters_ball(&p0, &p1, &c, reach),
                        by_distance,
                        "{p0:?} {p1:?}"
                    );
                    cases += by_distance as u32;
                }
            }
        }
        assert!(cases > 50, "the grid must exercise hits too ({cases})");
    }

    #[test]
    fn a_jump_through_a_circle_is_a_hit() {
        let o = Obstacle::Circle {
            center: [0.0f64, 0.0],
            radius: 0.2,
        };
        // Both end points are outside, the motion crosses the disc.
        assert!(o.swept_hit(&[-0.5, 0.0, 0.0], &[0.5, 0.0, 0.0], 0.0));
        // The agent radius widens the disc.
        assert!(!o.swept_hit(&[-0.5, 0.25, 0.0], &[0.5, 0.25, 0.0], 0.0));
        assert!(o.swept_hit(&[-0.5, 0.25, 0.0], &[0.5, 0.25, 0.0], 0.1));
    }

    #[test]
    fn cylinder_checks_height_over_the_crossing() {
        let o = Obstacle::Cylinder {
            center: [0.0f64, 0.0],
            radius: 0.5,
            z_min: 0.0,
            z_max: 2.0,
        };
        assert!(o.swept_hit(&[-1.0, 0.0, 1.0], &[1.0, 0.0, 1.0], 0.0));
        // Over the top.
        assert!(!o.swept_hit(&[-1.0, 0.0, 2.5], &[1.0, 0.0, 2.5], 0.0));
        // Climbing steeply: below the top at entry, above it at exit of the footprint.
        assert!(o.swept_hit(&[-1.0, 0.0, 1.0], &[1.0, 0.0, 4.0], 0.0));
        // Climbing, but above the top already where the footprint is entered (s = 0.25).
        assert!(!o.swept_hit(&[-1.0, 0.0, 2.1], &[1.0, 0.0, 4.0], 0.0));
        // Hovering inside the footprint.
        assert!(o.swept_hit(&[0.1, 0.1, 1.0], &[0.1, 0.1, 1.0], 0.0));
        // Beside it.
        assert!(!o.swept_hit(&[-1.0, 0.6, 1.0], &[1.0, 0.6, 1.0], 0.0));
    }

    #[test]
    fn cost_counts_hits_and_rejects_bad_fields() {
        let mut c = TrackingCost::<f32, 3, 2, 2>::new([1.0; 3], [1.0; 3], [1.0; 2], [0.0; 3]);
        let o = Obstacle::Circle {
            center: [0.0, 0.0],
            radius: 0.1,
        };
        assert!(c.add_obstacle(o).is_ok());
        assert!(c.add_obstacle(o).is_ok());
        assert_eq!(
            c.add_obstacle(o),
            Err(o),
            "a full list hands the obstacle back"
        );
        assert_eq!(c.obstacle_hits(&[-1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]), 2);
        assert!(c.validate().is_ok());
        c.r[1] = -1.0;
        assert_eq!(c.validate(), Err(ConfigError::Negative { field: "r" }));
        c.r[1] = 1.0;
        c.x_ref[0] = f32::NAN;
        assert_eq!(c.validate(), Err(ConfigError::NonFinite { field: "x_ref" }));
    }

    /// The chunk test (box first, swept tests only near) counts exactly the hits of the
    /// per-lane swept tests, for chunks that pass near, at and far beyond the skip margin.
    fn box_skip_keeps_every_hit<S: Scalar>() {
        let mut cost =
            TrackingCost::<S, 3, 2, 4>::new([S::ONE; 3], [S::ONE; 3], [S::ONE; 2], [S::ZERO; 3]);
        cost.agent_radius = S::from_f64(0.1);
        let discs = [([0.0, 0.0], 0.25), ([1.2, -0.4], 0.1), ([-0.7, 0.9], 0.4)];
        for (c, r) in discs {
            let disc = Obstacle::Circle {
                center: [S::from_f64(c[0]), S::from_f64(c[1])],
                radius: S::from_f64(r),
            };
            assert!(cost.add_obstacle(disc).is_ok());
        }
        let mut noise = crate::noise::NoiseKey::new(11).stream(0);
        let (mut skipped, mut hits) = (0, 0);
        // Under Miri (interpreted fixed-point arithmetic) a sample of the chunks.
        let chunks: u32 = if cfg!(miri) { 60 } else { 2000 };
        for chunk in 0..chunks {
            // Chunks centred anywhere in a 5 m square, spread 0.01 to 0.6 m, stepping up to 0.3 m.
            let centre = [
                2.5 * noise.next_normal::<f64>(),
                2.5 * noise.next_normal::<f64>(),
            ];
            let spread = 0.01 + 0.59 * (chunk % 7) as f64 / 6.0;
            let mut p0 = [[S::ZERO; 8]; 3];
            let mut p1 = [[S::ZERO; 8]; 3];
            for l in 0..8 {
                for k in 0..2 {
                    let a = centre[k] + spread * noise.next_normal::<f64>();
                    p0[k][l] = S::from_f64(a);
                    p1[k][l] = S::from_f64(a + 0.1 * noise.next_normal::<f64>());
                }
            }
            let mut lanes = [0u32; 8];
            cost.add_obstacle_hits_lanes(&p0, &p1, &mut lanes);
            let motion = LaneBox::of_motion(&p0, &p1);
            for l in 0..8 {
                let a = [p0[0][l], p0[1][l], S::ZERO];
                let b = [p1[0][l], p1[1][l], S::ZERO];
                assert_eq!(
                    lanes[l],
                    cost.obstacle_hits(&a, &b),
                    "chunk {chunk} lane {l}"
                );
                hits += lanes[l];
            }
            skipped += cost
                .obstacles()
                .iter()
                .filter(|o| match **o {
                    Obstacle::Circle { center, radius }
                    | Obstacle::Cylinder { center, radius, .. } => {
                        motion.clear_of(&center, radius + cost.agent_radius)
                    }
                })
                .count();
        }
        assert!(hits > chunks / 10, "the chunks must hit too ({hits})");
        assert!(
            skipped > chunks as usize * 3 / 2,
            "and the box must skip most discs ({skipped} of {})",
            3 * chunks
        );
    }

    #[test]
    fn box_skip_keeps_every_hit_in_every_scalar() {
        box_skip_keeps_every_hit::<f32>();
        box_skip_keeps_every_hit::<f64>();
        box_skip_keeps_every_hit::<crate::fixed::Fix32>();
        box_skip_keeps_every_hit::<crate::fixed::Fix64>();
    }

    #[test]
    fn box_of_nan_lanes_skips_nothing_it_should_not() {
        let mut p0 = [[0.0f32; 4]; 3];
        p0[0] = [f32::NAN, 5.0, 5.0, 5.0];
        let p1 = p0;
        let motion = LaneBox::of_motion(&p0, &p1);
        // The NaN lane may be left out of the box, or make every test unordered: far from
        // (0, 0) either way, near (5, 0) never skipped.
        assert!(!motion.clear_of(&[5.0, 0.0], 0.1));
        assert!(motion.clear_of(&[0.0, 0.0], 0.1) || motion.lo[0].is_nan());
    }

    #[test]
    fn bounds_clamp_and_validate() {
        let b = ControlBounds::symmetric([1.0f32, 2.0]);
        let mut u = [3.0, -3.0];
        b.clamp(&mut u);
        assert_eq!(u, [1.0, -2.0]);
        let bad = ControlBounds {
            lower: [1.0f32, 0.0],
            upper: [0.0, 1.0],
        };
        assert_eq!(
            bad.validate(),
            Err(ConfigError::EmptyRange { field: "bounds" })
        );
    }
}
