//! One colour per agent that keeps up to 64 agents apart: hues a golden angle (137.5 degrees)
//! apart, so that neighbouring indices get far-apart hues and every new index falls in the
//! largest gap left, with three lightness levels in turn, so that two agents whose hues come
//! close (more than 20 agents) still differ in lightness.

use plotters::style::{Color, HSLColor, RGBColor};

/// The golden angle as a fraction of the full circle.
const GOLDEN: f64 = 0.381_966_011_250_105;

/// Agent `i`'s colour.
pub fn agent(i: usize) -> RGBColor {
    let hue = (i as f64 * GOLDEN).fract();
    let lightness = [0.42, 0.30, 0.56][i % 3];
    let (r, g, b) = HSLColor(hue, 0.85, lightness).rgb();
    RGBColor(r, g, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixty_four_agents_get_colours_far_apart() {
        let c: Vec<RGBColor> = (0..64).map(agent).collect();
        let mut closest = f64::INFINITY;
        for (i, a) in c.iter().enumerate() {
            for b in &c[i + 1..] {
                let d = ((a.0 as f64 - b.0 as f64).powi(2)
                    + (a.1 as f64 - b.1 as f64).powi(2)
                    + (a.2 as f64 - b.2 as f64).powi(2))
                .sqrt();
                closest = closest.min(d);
            }
        }
        // 30 of 441 (the RGB cube's diagonal): visibly different side by side.
        assert!(closest > 30.0, "closest pair {closest:.1} apart");
    }
}
