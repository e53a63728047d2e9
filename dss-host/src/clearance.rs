//! Closest approaches over one step, for the metrics: between two agents, and between an agent
//! and an obstacle. Each moves in a straight line over the step (relative motion of two agents
//! is linear too), as in the continuous collision checks.
//!
//! A clearance is surface to surface: the distance between the centres less both radii, or the
//! distance from the agent's centre to the obstacle's solid less the agent's radius. Negative
//! means overlap; a collision event is a step whose swept test finds contact.

use dss_core::cost::closest_approach_sq;
use dss_core::Obstacle;

/// Golden-section steps for a cylinder: the interval shrinks by 0.618 per step, so 60 steps
/// leave a bracket of 3e-13 of the step.
const GOLDEN_STEPS: usize = 60;

/// The least clearance between two agents of radius `radius` moving from `a0` to `a1` and from
/// `b0` to `b1` over the step.
pub fn agents(a0: &[f64; 3], a1: &[f64; 3], b0: &[f64; 3], b1: &[f64; 3], radius: f64) -> f64 {
    let rel0 = [a0[0] - b0[0], a0[1] - b0[1], a0[2] - b0[2]];
    let rel1 = [a1[0] - b1[0], a1[1] - b1[1], a1[2] - b1[2]];
    closest_approach_sq(&rel0, &rel1, &[0.0; 3]).sqrt() - 2.0 * radius
}

/// The least clearance between an agent of radius `radius` moving from `p0` to `p1` and the
/// obstacle `o`. A disc is exact (the closest approach in the plane); a cylinder is the least
/// distance to the solid cylinder along the segment, a convex function of the segment
/// parameter, found by golden-section search.
pub fn obstacle(o: &Obstacle<f64>, p0: &[f64; 3], p1: &[f64; 3], radius: f64) -> f64 {
    match *o {
        Obstacle::Circle { center, radius: r } => {
            closest_approach_sq(&[p0[0], p0[1]], &[p1[0], p1[1]], &center).sqrt() - r - radius
        }
        Obstacle::Cylinder {
            center,
            radius: r,
            z_min,
            z_max,
        } => {
            let at = |s: f64| {
                let p: [f64; 3] = core::array::from_fn(|k| p0[k] + s * (p1[k] - p0[k]));
                let planar = ((p[0] - center[0]).hypot(p[1] - center[1]) - r).max(0.0);
                let vertical = (z_min - p[2]).max(p[2] - z_max).max(0.0);
                planar.hypot(vertical)
            };
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            let g = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..GOLDEN_STEPS {
                let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
                if at(m1) <= at(m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            at(0.0).min(at(1.0)).min(at((lo + hi) / 2.0)) - radius
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agents_passing_through_each_other_overlap() {
        // Head-on, swapping places within one step: they meet in the middle.
        let c = agents(
            &[-1.0, 0.0, 0.0],
            &[1.0, 0.0, 0.0],
            &[1.0, 0.0, 0.0],
            &[-1.0, 0.0, 0.0],
            0.1,
        );
        assert!((c + 0.2).abs() < 1e-12, "{c}");
        // Parallel, 0.5 m apart: 0.3 m clear.
        let c = agents(
            &[0.0, 0.0, 0.0],
            &[1.0, 0.0, 0.0],
            &[0.0, 0.5, 0.0],
            &[1.0, 0.5, 0.0],
            0.1,
        );
        assert!((c - 0.3).abs() < 1e-12, "{c}");
    }

    #[test]
    fn disc_and_cylinder_clearances() {
        let disc = Obstacle::Circle {
            center: [0.0, 0.0],
            radius: 0.25,
        };
        let c = obstacle(&disc, &[-1.0, 0.5, 0.0], &[1.0, 0.5, 0.0], 0.1);
        assert!((c - 0.15).abs() < 1e-12, "{c}");
        let cyl = Obstacle::Cylinder {
            center: [0.0, 0.0],
            radius: 0.25,
            z_min: 0.0,
            z_max: 3.0,
        };
        // Beside it at mid-height: as the disc.
        let c = obstacle(&cyl, &[-1.0, 0.5, 1.5], &[1.0, 0.5, 1.5], 0.1);
        assert!((c - 0.15).abs() < 1e-9, "{c}");
        // Over its top, 0.4 m above: 0.3 m clear.
        let c = obstacle(&cyl, &[-1.0, 0.0, 3.4], &[1.0, 0.0, 3.4], 0.1);
        assert!((c - 0.3).abs() < 1e-9, "{c}");
        // Through it: inside, the distance to the solid is 0, the clearance minus the radius.
        let c = obstacle(&cyl, &[-1.0, 0.0, 1.0], &[1.0, 0.0, 1.0], 0.1);
        assert!((c + 0.1).abs() < 1e-9, "{c}");
        // Towards its rim corner from above and outside: the end is the closest point.
        let c = obstacle(&cyl, &[1.0, 0.0, 4.0], &[0.55, 0.0, 3.4], 0.1);
        assert!((c - 0.4).abs() < 1e-9, "{c}");
    }
}
