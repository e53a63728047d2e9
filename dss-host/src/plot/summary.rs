//! The summary figure: over the run's time, the closest approach of any two agents against the
//! contact distance, the completion and the swarm's stage cost; the ADMM residuals per round
//! (mean over the ticks, log scale); the compute time per tick; and the run's settings.

use super::{err, mesh, text, Picture, Run};
use crate::series::Series;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The summary figure of a run.
pub(super) struct Summary<'a>(pub Run<'a>);

/// One line of a panel: its name, colour and points.
type Line<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// The colours of the lines of a panel, in order.
const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

impl Picture for Summary<'_> {
    const NAME: &'static str = "summary";
    const SIZE: (u32, u32) = (1350, 820);

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let Run { result, scenario } = self.0;
        let outcome = format!("{} agents, {} ticks", result.agents, result.ticks);
        let area = self.0.titled(root, &outcome)?;
        let panels = area.split_evenly((2, 3));
        let s = &result.series;
        let dt = scenario.dt;
        let over_time = |v: &[f64]| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .map(|(k, y)| ((k + 1) as f64 * dt, *y))
                .collect()
        };
        let contact = 2.0 * scenario.agent_radius;
        let separation = over_time(&s.min_distance_m);
        let floor = Some((contact, "contact (2 × agent radius)"));
        let lines = [("closest pair, centre to centre", COLOURS[0], separation)];
        panel(
            &panels[0],
            "closest approach",
            "distance (m)",
            &lines,
            floor,
        )?;
        let n = result.agents.max(1) as f64;
        let within: Vec<f64> = s
            .within_goal
            .iter()
            .map(|&k| 100.0 * k as f64 / n)
            .collect();
        let lines = [(
            "agents within the goal tolerance",
            COLOURS[2],
            over_time(&within),
        )];
        panel(&panels[1], "completion", "completion (%)", &lines, None)?;
        let lines = [(
            "stage cost, summed over agents",
            COLOURS[3],
            over_time(&s.stage_cost),
        )];
        panel(&panels[2], "cost per tick", "cost", &lines, None)?;
        residuals(&panels[3], s)?;
        let ms: Vec<f64> = s.tick_wall_s.iter().map(|t| 1e3 * t).collect();
        let lines = [("wall time of the tick", COLOURS[1], over_time(&ms))];
        panel(
            &panels[4],
            "compute time per tick",
            "time (ms)",
            &lines,
            None,
        )?;
        facts(&panels[5], self.0)
    }
}

/// A panel of `lines` over the run's time (s), from 0 up, with an optional dashed line at
/// `floor` and its name.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    lines: &[Line],
    floor: Option<(f64, &str)>,
) -> Result<(), String> {
    let points = lines.iter().flat_map(|(_, _, p)| p);
    let x_max = points.clone().map(|p| p.0).fold(0.0, f64::max).max(1e-3);
    let mut y_max = points
        .map(|p| p.1)
        .filter(|y| y.is_finite())
        .fold(0.0, f64::max);
    if let Some((y, _)) = floor {
        y_max = y_max.max(y);
    }
    // Headroom above the data for the legend in the upper right corner.
    let y_max = if y_max > 0.0 { y_max * 1.25 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, text(16.0))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(err)?;
    mesh(&mut chart.configure_mesh(), "time (s)", y_desc, 12.0, 13.0)
        .draw()
        .map_err(err)?;
    for (name, colour, p) in lines {
        let c = *colour;
        chart
            .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
            .map_err(err)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    if let Some((y, name)) = floor {
        let red = RGBColor(200, 0, 0);
        let dashed = DashedLineSeries::new([(0.0, y), (x_max, y)], 6, 4, red.stroke_width(1));
        chart
            .draw_series(dashed)
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], red));
    }
    series_legend(&mut chart)
}

/// The series' names in the panel's upper right corner.
fn series_legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font(text(12.0))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)
}

/// The ADMM residuals per round, mean over the ticks, on a log scale; a note without ADMM.
fn residuals<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &Series,
) -> Result<(), String> {
    let mean = series.mean_residuals();
    let names = [
        "primal, states",
        "primal, controls",
        "dual, states",
        "dual, controls",
    ];
    let lines: Vec<Line> = (0..4)
        .map(|k| {
            let points = mean.iter().enumerate().map(|(r, v)| (r as f64, v[k]));
            let positive = points.filter(|p| p.1 > 0.0 && p.1.is_finite()).collect();
            (names[k], COLOURS[k], positive)
        })
        .collect();
    let values = lines.iter().flat_map(|(_, _, p)| p).map(|p| p.1);
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), y| {
        (lo.min(y), hi.max(y))
    });
    let caption = "ADMM residuals per round (mean over ticks)";
    if !lo.is_finite() {
        let area = area.titled(caption, text(16.0)).map_err(err)?;
        let note = "no ADMM rounds in this run (centralized, or the firmware swarm)";
        return area.draw_text(note, &text(13.0), (20, 60)).map_err(err);
    }
    let rounds = mean.len().saturating_sub(1).max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, text(16.0))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..rounds, (lo / 2.0..hi * 8.0).log_scale())
        .map_err(err)?;
    mesh(
        &mut chart.configure_mesh(),
        "ADMM round",
        "residual (norm)",
        12.0,
        13.0,
    )
    .x_label_formatter(&|x| format!("{x:.0}"))
    .y_label_formatter(&|y| format!("{y:.0e}"))
    .draw()
    .map_err(err)?;
    for (name, colour, points) in lines {
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    series_legend(&mut chart)
}

/// The run's settings and outcome as text.
fn facts<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, run: Run) -> Result<(), String> {
    let Run {
        result: r,
        scenario: s,
    } = run;
    let lines = [
        format!(
            "{} {} agents, {} mode, {}",
            r.agents,
            s.system.name(),
            r.mode,
            r.optimizer
        ),
        format!(
            "{} ticks of {} s ({:.1} s), seed {}",
            r.ticks,
            s.dt,
            r.ticks as f64 * s.dt,
            r.seed
        ),
        format!(
            "samples {}, horizon {}, ADMM rounds {}, SS iterations {}",
            r.settings.samples,
            r.settings.horizon,
            r.settings.admm_rounds,
            r.settings.ss_iterations
        ),
        format!(
            "agent radius {} m, goal tolerance {} m",
            s.agent_radius, s.goal_tolerance
        ),
        format!("completion {:.1} %", r.completion_percent),
        format!(
            "collisions: {} inter-agent, {} obstacle",
            r.inter_agent_collisions, r.obstacle_collisions
        ),
        format!("trajectory cost {:.2}", r.trajectory_cost),
        format!("wall time {:.2} s on {} threads", r.wall_time_s, r.threads),
    ];
    let mut y = 40;
    for line in lines {
        area.draw_text(&line, &text(14.0), (20, y)).map_err(err)?;
        y += 24;
    }
    Ok(())
}
