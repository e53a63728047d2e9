//! One colour per agent that keeps up to 64 agents apart: hues a golden angle (137.5 degrees)
//! apart, so that neighbouring indices get far-apart hues and every new index falls in the
//! largest gap left, full saturation, with four lightness levels in turn, so that two agents
//! whose hues come close (indices 21, 34 or 55 apart) still differ in lightness. Of the cycles
//! of three to five levels between 0.25 and 0.55 (dark enough on white) this one keeps the 64
//! agents' closest pair furthest apart (33 in RGB).

use plotters::style::{Color, HSLColor, RGBColor};

/// The golden angle as a fraction of the full circle.
const GOLDEN: f64 = 0.381_966_011_250_105;

/// Agent `i`'s colour.
pub fn agent(i: usize) -> RGBColor {
    let hue = (i as f64 * GOLDEN).fract();
    let lightness = [0.45, 0.35, 0.25, 0.55][i % 4];
    let (r, g, b) = HSLColor(hue, 1.0, lightness).rgb();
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
