//! The trajectory picture (like the paper's Fig. 1): dots at the starts, crosses at the goals,
//! obstacles as circles, executed trajectories as lines, one colour per agent; SVG and PNG.
//! Drawn without text, so that no font has to be installed.

use crate::scenario::{goal_position, Scenario};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Writes `trajectories.svg` and `trajectories.png` into `dir`.
pub fn draw(scenario: &Scenario, trajectories: &[Vec<[f64; 3]>], dir: &Path) -> Result<(), String> {
    let svg = dir.join("trajectories.svg");
    let png = dir.join("trajectories.png");
    let root = SVGBackend::new(&svg, (800, 800)).into_drawing_area();
    render(scenario, trajectories, &root)?;
    root.present().map_err(|e| e.to_string())?;
    let root = BitMapBackend::new(&png, (800, 800)).into_drawing_area();
    render(scenario, trajectories, &root)?;
    root.present().map_err(|e| e.to_string())
}

fn render<DB: DrawingBackend>(
    scenario: &Scenario,
    trajectories: &[Vec<[f64; 3]>],
    root: &DrawingArea<DB, Shift>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    // A square view around everything drawn, with a margin.
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut grow = |p: [f64; 2], r: f64| {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] - r);
            hi[k] = hi[k].max(p[k] + r);
        }
    };
    for t in trajectories {
        for p in t {
            grow([p[0], p[1]], 0.0);
        }
    }
    for a in &scenario.agents {
        let g = goal_position(scenario, &a.goal);
        grow([g[0], g[1]], 0.0);
    }
    for o in &scenario.obstacles {
        grow(o.center, o.radius);
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3) * 1.1;
    let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let (x0, x1) = (mid[0] - span / 2.0, mid[0] + span / 2.0);
    let (y0, y1) = (mid[1] - span / 2.0, mid[1] + span / 2.0);
    let mut chart = ChartBuilder::on(root)
        .margin(20)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let px_per_m = 760.0 / span;
    for o in &scenario.obstacles {
        let radius = (o.radius * px_per_m).round().max(1.0) as i32;
        chart
            .draw_series(std::iter::once(Circle::new(
                (o.center[0], o.center[1]),
                radius,
                BLACK.mix(0.3).filled(),
            )))
            .map_err(err)?;
    }
    let n = trajectories.len().max(1);
    for (i, t) in trajectories.iter().enumerate() {
        let colour = HSLColor(i as f64 / n as f64, 0.8, 0.45);
        chart
            .draw_series(LineSeries::new(
                t.iter().map(|p| (p[0], p[1])),
                colour.stroke_width(2),
            ))
            .map_err(err)?;
        if let Some(start) = t.first() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (start[0], start[1]),
                    5,
                    colour.filled(),
                )))
                .map_err(err)?;
        }
        if let Some(a) = scenario.agents.get(i) {
            let g = goal_position(scenario, &a.goal);
            chart
                .draw_series(std::iter::once(Cross::new(
                    (g[0], g[1]),
                    7,
                    colour.stroke_width(3),
                )))
                .map_err(err)?;
        }
    }
    Ok(())
}
