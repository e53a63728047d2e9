//! The trajectory picture (like the paper's Fig. 1), seen from above, axes in metres at one
//! scale: obstacles, each agent's executed path in its colour with a mark every second, its start
//! (a dot), its goal (a cross under the dot, so that a swap shows both) with the goal tolerance
//! around it, its final position (a square, hollow where it missed its goal), collisions and
//! faults where they happened, planned trajectories at the chosen ticks dashed, the agents'
//! numbers where they fit; a title line with the run's outcome and a legend beside the map.
//!
//! Quadcopter obstacles are vertical cylinders: from above, a disc with an outline (the solid's
//! footprint) labelled with its height range, which is what tells whether a path across it went
//! over or through it; a side view would hide the agents behind each other.

use super::{err, mesh, palette, text, Picture, Run};
use crate::scenario::goal_position;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The map and its legend, with the title line.
pub(super) struct Trajectories<'a>(pub Run<'a>);

/// The chart of the map: metres on both axes.
type Map<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The legend column's width (pixels).
const LEGEND: u32 = 190;
/// Margin, x-label and y-label areas of the map (pixels).
const MARGIN: u32 = 12;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 56;

impl Picture for Trajectories<'_> {
    const NAME: &'static str = "trajectories";
    const SIZE: (u32, u32) = (1090, 900);

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let result = self.0.result;
        let outcome = format!(
            "completion {:.1} % · collisions {} agent, {} obstacle",
            result.completion_percent, result.inter_agent_collisions, result.obstacle_collisions
        );
        let area = self.0.titled(root, &outcome)?;
        let (w, _) = area.dim_in_pixel();
        let (map_area, legend_area) = area.split_horizontally(w - LEGEND);
        let mut map = self.map(&map_area)?;
        self.draw_map(&mut map)?;
        legend(&legend_area, self.0)
    }
}

impl Trajectories<'_> {
    /// The chart: a view around everything drawn, metres at the same scale on both axes.
    fn map<'b, DB: DrawingBackend>(
        &self,
        area: &'b DrawingArea<DB, Shift>,
    ) -> Result<Map<'b, DB>, String> {
        let (w, h) = area.dim_in_pixel();
        let px = [
            (w - 2 * MARGIN - Y_LABELS) as f64,
            (h - 2 * MARGIN - X_LABELS) as f64,
        ];
        let (lo, hi) = self.bounds();
        let m_per_px = ((hi[0] - lo[0]) / px[0]).max((hi[1] - lo[1]) / px[1]) * 1.08;
        let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let half = |k: usize| m_per_px.max(1e-6) * px[k] / 2.0;
        let mut chart = ChartBuilder::on(area)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(
                mid[0] - half(0)..mid[0] + half(0),
                mid[1] - half(1)..mid[1] + half(1),
            )
            .map_err(err)?;
        mesh(&mut chart.configure_mesh(), "x (m)", "y (m)", 13.0, 15.0)
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(err)?;
        Ok(chart)
    }

    /// The corners of everything drawn: paths, plans, goals with their tolerance, obstacles.
    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let Run { result, scenario } = self.0;
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut grow = |p: [f64; 2], r: f64| {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k] - r);
                hi[k] = hi[k].max(p[k] + r);
            }
        };
        let plans = result.series.plans.iter().flat_map(|p| &p.paths);
        for p in result.trajectories.iter().chain(plans).flatten() {
            grow([p[0], p[1]], 0.0);
        }
        for a in &scenario.agents {
            let g = goal_position(scenario, &a.goal);
            grow([g[0], g[1]], scenario.goal_tolerance);
        }
        for o in &scenario.obstacles {
            grow(o.center, o.radius);
        }
        if !lo[0].is_finite() {
            return ([-1.0; 2], [1.0; 2]);
        }
        (lo, hi)
    }

    /// Everything on the map, bottom layer first.
    fn draw_map<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        let Run { result, scenario } = self.0;
        let px_per_m = {
            let (x, _) = map.plotting_area().get_pixel_range();
            let range = map.x_range();
            (x.end - x.start) as f64 / (range.end - range.start)
        };
        let px = |m: f64| (m * px_per_m).round().max(1.0) as i32;
        for o in &scenario.obstacles {
            let at = (o.center[0], o.center[1]);
            let disc = Circle::new(at, px(o.radius), BLACK.mix(0.25).filled());
            let rim = Circle::new(at, px(o.radius), BLACK.stroke_width(2));
            map.draw_series([disc, rim]).map_err(err)?;
            if let Some([z0, z1]) = o.z {
                // Under the disc, whatever its size on the map.
                let label = format!("z {z0:.1}–{z1:.1} m");
                let style = text(12.0).pos(Pos::new(HPos::Center, VPos::Top));
                let below = (o.center[0], o.center[1] - o.radius);
                let mark = EmptyElement::at(below) + Text::new(label, (0, 4), style);
                map.draw_series([mark]).map_err(err)?;
            }
        }
        let goals: Vec<(f64, f64)> = scenario
            .agents
            .iter()
            .map(|a| {
                let g = goal_position(scenario, &a.goal);
                (g[0], g[1])
            })
            .collect();
        for (i, g) in goals.iter().enumerate() {
            let ring = Circle::new(*g, px(scenario.goal_tolerance), palette::agent(i).mix(0.5));
            map.draw_series([ring]).map_err(err)?;
        }
        self.draw_plans(map)?;
        self.draw_paths(map)?;
        for (i, g) in goals.iter().enumerate() {
            // Arms longer than the final square and the start dot drawn over it, so that a goal
            // shows where an agent ended or another started.
            let under = Cross::new(*g, 12, WHITE.stroke_width(5));
            let cross = Cross::new(*g, 12, palette::agent(i).stroke_width(2));
            map.draw_series([under, cross]).map_err(err)?;
        }
        self.draw_finals(map)?;
        self.draw_starts(map)?;
        self.draw_events(map)?;
        labels(map, &result.trajectories)
    }

    /// The planned trajectories at the plan ticks: dashed, from the agent's position then.
    fn draw_plans<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        for plan in &self.0.result.series.plans {
            for (i, path) in plan.paths.iter().enumerate() {
                let points: Vec<(f64, f64)> = path.iter().map(|p| (p[0], p[1])).collect();
                let style = palette::agent(i).mix(0.8).stroke_width(1);
                map.draw_series(DashedLineSeries::new(points, 5, 4, style))
                    .map_err(err)?;
            }
        }
        Ok(())
    }

    /// The executed paths, with a mark every second of run time.
    fn draw_paths<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        let Run { result, scenario } = self.0;
        let per_second = (1.0 / scenario.dt).round().max(1.0) as usize;
        for (i, t) in result.trajectories.iter().enumerate() {
            let colour = palette::agent(i);
            let line = LineSeries::new(t.iter().map(|p| (p[0], p[1])), colour.stroke_width(2));
            map.draw_series(line).map_err(err)?;
            let marks = t.iter().step_by(per_second).skip(1);
            let style = BLACK.mix(0.7).filled();
            map.draw_series(marks.map(|p| Circle::new((p[0], p[1]), 2, style)))
                .map_err(err)?;
        }
        Ok(())
    }

    /// Final squares, larger than the start dots drawn over them so that their corners show
    /// (hollow: the agent missed its goal).
    fn draw_finals<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        let result = self.0.result;
        for (i, t) in result.trajectories.iter().enumerate() {
            let colour = palette::agent(i);
            let Some(end) = t.last() else { continue };
            let arrived = result.per_agent.get(i).is_some_and(|a| a.arrived);
            let square = |style: ShapeStyle| {
                EmptyElement::at((end[0], end[1])) + Rectangle::new([(-8, -8), (8, 8)], style)
            };
            let fill = if arrived {
                colour.filled()
            } else {
                WHITE.filled()
            };
            map.draw_series([square(fill), square(colour.stroke_width(2))])
                .map_err(err)?;
        }
        Ok(())
    }

    /// Start dots, outlined, over the goal crosses and the final squares.
    fn draw_starts<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        for (i, t) in self.0.result.trajectories.iter().enumerate() {
            let Some(start) = t.first() else { continue };
            let at = (start[0], start[1]);
            let dot = [
                Circle::new(at, 6, BLACK.filled()),
                Circle::new(at, 5, palette::agent(i).filled()),
            ];
            map.draw_series(dot).map_err(err)?;
        }
        Ok(())
    }

    /// Collisions (red rings where contact began) and faults (black triangles, named).
    fn draw_events<DB: DrawingBackend>(&self, map: &mut Map<DB>) -> Result<(), String> {
        let Run { result, scenario } = self.0;
        let at = |agent: usize, tick: u32| {
            let t = &result.trajectories[agent];
            t.get(tick as usize + 1).or(t.last()).map(|p| (p[0], p[1]))
        };
        let mut rings = Vec::new();
        for (a, outcome) in result.per_agent.iter().enumerate() {
            for c in outcome
                .collisions_with_agents
                .iter()
                .filter(|c| c.agent > a)
            {
                if let (Some(p), Some(q)) = (at(a, c.tick), at(c.agent, c.tick)) {
                    rings.push(((p.0 + q.0) / 2.0, (p.1 + q.1) / 2.0));
                }
            }
            let hits = outcome.collisions_with_obstacles.iter();
            rings.extend(hits.filter_map(|c| at(a, c.tick)));
        }
        let red = RGBColor(220, 0, 0).stroke_width(2);
        map.draw_series(rings.iter().map(|p| Circle::new(*p, 10, red)))
            .map_err(err)?;
        for f in &scenario.faults {
            let Some(p) = at(f.agent, f.tick.saturating_sub(1)) else {
                continue;
            };
            let name = format!("{:?}", f.kind).to_lowercase();
            let mark = EmptyElement::at(p)
                + TriangleMarker::new((0, 0), 7, BLACK.filled())
                + Text::new(name, (8, -16), text(12.0));
            map.draw_series([mark]).map_err(err)?;
        }
        Ok(())
    }
}

/// Each agent's number beside its start, where it does not overlap a number already placed.
fn labels<DB: DrawingBackend>(map: &mut Map<DB>, paths: &[Vec<[f64; 3]>]) -> Result<(), String> {
    let mut placed: Vec<(i32, i32)> = Vec::new();
    let mut fits = Vec::new();
    for (i, t) in paths.iter().enumerate() {
        let Some(start) = t.first() else { continue };
        let (x, y) = map.backend_coord(&(start[0], start[1]));
        let free = |(u, v): &(i32, i32)| (u - x).abs() > 22 || (v - y).abs() > 14;
        if placed.iter().all(free) {
            placed.push((x, y));
            fits.push((i, (start[0], start[1])));
        }
    }
    let labels = fits.into_iter().map(|(i, at)| {
        let mut style = text(13.0);
        style.color = palette::agent(i).to_backend_color();
        EmptyElement::at(at) + Text::new(i.to_string(), (7, -19), style)
    });
    map.draw_series(labels).map_err(err)?;
    Ok(())
}

/// The legend column: what each mark means.
fn legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, run: Run) -> Result<(), String> {
    let grey = RGBColor(90, 90, 90);
    let names = [
        "start",
        "goal",
        "final, at goal",
        "final, missed",
        "every 1 s",
        "goal tolerance",
        "collision",
        "fault",
    ];
    let mut y = 60;
    for (k, name) in names.into_iter().enumerate() {
        let p = (22, y);
        match k {
            0 => draw_on(area, Circle::new(p, 5, grey.filled())),
            1 => draw_on(area, Cross::new(p, 8, grey.stroke_width(2))),
            2 => draw_on(area, square(p, grey.filled())),
            3 => draw_on(area, square(p, grey.stroke_width(2))),
            4 => draw_on(area, Circle::new(p, 2, BLACK.mix(0.7).filled())),
            5 => draw_on(area, Circle::new(p, 8, grey.mix(0.5))),
            6 => draw_on(area, Circle::new(p, 8, RGBColor(220, 0, 0).stroke_width(2))),
            _ => draw_on(area, TriangleMarker::new(p, 7, BLACK.filled())),
        }?;
        area.draw_text(name, &text(14.0), (42, y - 8))
            .map_err(err)?;
        y += 28;
    }
    if !run.result.series.plans.is_empty() {
        let ticks: Vec<String> = run
            .result
            .series
            .plans
            .iter()
            .map(|p| p.tick.to_string())
            .collect();
        let dash = PathElement::new([(10, y), (18, y)], grey);
        draw_on(area, dash)?;
        draw_on(area, PathElement::new([(24, y), (32, y)], grey))?;
        area.draw_text("plan at tick", &text(14.0), (42, y - 8))
            .map_err(err)?;
        area.draw_text(&ticks.join(", "), &text(14.0), (42, y + 8))
            .map_err(err)?;
        y += 44;
    }
    let s = run.scenario;
    let facts = [
        format!("{} {} agents", run.result.agents, s.system.name()),
        format!("{} ticks of {} s", run.result.ticks, s.dt),
        format!("agent radius {} m", s.agent_radius),
        format!("goal tolerance {} m", s.goal_tolerance),
    ];
    for line in facts {
        area.draw_text(&line, &text(13.0), (10, y)).map_err(err)?;
        y += 20;
    }
    Ok(())
}

/// The final-position square (side 16 pixels) centred at `p`.
fn square(p: (i32, i32), style: ShapeStyle) -> Rectangle<(i32, i32)> {
    Rectangle::new([(p.0 - 8, p.1 - 8), (p.0 + 8, p.1 + 8)], style)
}

/// Draws `element` (in pixels) on `area`.
fn draw_on<DB: DrawingBackend, E>(area: &DrawingArea<DB, Shift>, element: E) -> Result<(), String>
where
    for<'e> &'e E: PointCollection<'e, (i32, i32)>,
    E: Drawable<DB>,
{
    area.draw(&element).map_err(err)
}
