//! `replay.html`: the run in a browser, one self-contained file (no network: the page, its
//! script and the run's data are all inline). The data is the run as JSON in a
//! `<script type="application/json">` element: every agent's executed positions per tick, goals,
//! radius, goal tolerance, obstacles, contact and fault events, the planned trajectories
//! recorded at the plan ticks and the agents' colours from [`crate::plot::palette`], so that
//! the page shows the pictures' colours without a palette of its own. The script
//! (`assets/replay/replay.js`) draws it on a canvas: agents over time with a slider and a
//! play button, trails, obstacles, goals, collision marks and the plans of a chosen agent.
//!
//! Positions are written to 0.1 mm (four decimals, the shortest text that reads back to the
//! rounded value), every tick kept.

use crate::metrics::RunResult;
use crate::plot::palette;
use crate::scenario::{goal_position, Fault, Scenario, System};
use serde::Serialize;
use std::path::Path;

/// The page, with `/*DATA*/` and `/*SCRIPT*/` where the run and the script go.
const PAGE: &str = include_str!("../assets/replay/replay.html");
/// The drawing script.
const SCRIPT: &str = include_str!("../assets/replay/replay.js");

/// What the page shows, as its script reads it.
#[derive(Serialize)]
struct Data<'a> {
    /// The title line: scenario, mode, optimizer, seed.
    title: String,
    /// The outcome line: completion and collision events.
    outcome: String,
    /// Control period (s).
    dt: f64,
    /// Ticks run: positions hold `ticks + 1` samples per agent.
    ticks: u32,
    /// Agent radius and goal tolerance (m).
    radius: f64,
    tolerance: f64,
    /// Per agent: `#rrggbb`.
    colours: Vec<String>,
    /// The collision marks' colour.
    contact_colour: &'static str,
    /// Per agent: the goal `[x, y, z]`.
    goals: Vec<[f64; 3]>,
    /// Per agent: `x0, y0, x1, y1, ...`, one pair per tick from the start.
    xy: Vec<Vec<f64>>,
    /// Per agent: the height per tick (quadcopters only; empty otherwise).
    z: Vec<Vec<f64>>,
    /// Per agent: within the goal tolerance at the end.
    arrived: Vec<bool>,
    /// Obstacles: centre, radius, height range of a cylinder.
    obstacles: Vec<Obstacle>,
    /// Collision events, in the order of `per_agent`.
    contacts: Vec<Contact>,
    /// Agent faults.
    faults: &'a [Fault],
    /// Planned trajectories, by plan tick ascending.
    plans: Vec<Plan>,
}

/// An obstacle as the page draws it.
#[derive(Serialize)]
struct Obstacle {
    c: [f64; 2],
    r: f64,
    z: Option<[f64; 2]>,
}

/// A collision event: contact began in the step from `tick` to `tick + 1`, between agent `a`
/// and agent `b` or obstacle `o`.
#[derive(Serialize)]
struct Contact {
    tick: u32,
    a: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    b: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    o: Option<usize>,
}

/// Every agent's plan at one tick: per agent `x0, y0, x1, y1, ...` over the horizon (empty for
/// an agent that was down).
#[derive(Serialize)]
struct Plan {
    tick: u32,
    xy: Vec<Vec<f64>>,
}

/// `v` to 0.1 mm, without a negative zero.
fn compact(v: f64) -> f64 {
    (v * 1e4).round() / 1e4 + 0.0
}

/// The x, y pairs of `points`, flat and compact.
fn flat_xy(points: &[[f64; 3]]) -> Vec<f64> {
    points
        .iter()
        .flat_map(|p| [compact(p[0]), compact(p[1])])
        .collect()
}

impl<'a> Data<'a> {
    fn of(result: &'a RunResult, scenario: &Scenario) -> Self {
        let r = result;
        let mut contacts = Vec::new();
        for (a, outcome) in r.per_agent.iter().enumerate() {
            let with_agents = outcome.collisions_with_agents.iter();
            contacts.extend(with_agents.filter(|c| c.agent > a).map(|c| Contact {
                tick: c.tick,
                a,
                b: Some(c.agent),
                o: None,
            }));
            let with_obstacles = outcome.collisions_with_obstacles.iter();
            contacts.extend(with_obstacles.map(|c| Contact {
                tick: c.tick,
                a,
                b: None,
                o: Some(c.obstacle),
            }));
        }
        let mut plans: Vec<Plan> = (r.series.plans.iter())
            .map(|p| Plan {
                tick: p.tick,
                xy: p.paths.iter().map(|path| flat_xy(path)).collect(),
            })
            .collect();
        plans.sort_by_key(|p| p.tick);
        let heights = |t: &Vec<[f64; 3]>| t.iter().map(|p| compact(p[2])).collect();
        Data {
            title: format!(
                "{} · {} {} · seed {}",
                r.scenario, r.mode, r.optimizer, r.seed
            ),
            outcome: format!(
                "completion {:.1} % · collisions {} agent, {} obstacle",
                r.completion_percent, r.inter_agent_collisions, r.obstacle_collisions
            ),
            dt: scenario.dt,
            ticks: (r.trajectories.iter())
                .map(|t| t.len().saturating_sub(1) as u32)
                .max()
                .unwrap_or(0),
            radius: scenario.agent_radius,
            tolerance: scenario.goal_tolerance,
            colours: (0..r.trajectories.len())
                .map(|i| {
                    let c = palette::agent(i);
                    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
                })
                .collect(),
            contact_colour: "#dc0000",
            goals: (scenario.agents.iter())
                .map(|a| goal_position(scenario, &a.goal).map(compact))
                .collect(),
            xy: r.trajectories.iter().map(|t| flat_xy(t)).collect(),
            z: match scenario.system {
                System::Quadcopter => r.trajectories.iter().map(heights).collect(),
                System::Unicycle | System::Dubins => Vec::new(),
            },
            arrived: r.per_agent.iter().map(|a| a.arrived).collect(),
            obstacles: (scenario.obstacles.iter())
                .map(|o| Obstacle {
                    c: o.center,
                    r: o.radius,
                    z: o.z,
                })
                .collect(),
            contacts,
            faults: &r.faults,
            plans,
        }
    }
}

/// The page of `result`: the template with the run's data and the script inline.
pub fn page(result: &RunResult, scenario: &Scenario) -> Result<String, serde_json::Error> {
    let json = serde_json::to_string(&Data::of(result, scenario))?;
    // JSON text inside a script element: `<` escaped, so that no `</script>` in a name can end it.
    let json = json.replace('<', "\\u003c");
    Ok(PAGE
        .replacen("/*DATA*/", &json, 1)
        .replacen("/*SCRIPT*/", SCRIPT, 1))
}

/// Writes `replay.html` of `result` into `dir`.
pub fn write(result: &RunResult, scenario: &Scenario, dir: &Path) -> std::io::Result<()> {
    let html = page(result, scenario).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("replay.html"), html)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_written_to_a_tenth_of_a_millimetre() {
        assert_eq!(
            serde_json::to_string(&compact(1.234_567_8)).unwrap(),
            "1.2346"
        );
        assert_eq!(serde_json::to_string(&compact(-0.000_01)).unwrap(), "0.0");
        assert_eq!(serde_json::to_string(&compact(-1.6)).unwrap(), "-1.6");
    }

    #[test]
    fn the_page_is_one_file_with_the_data_and_the_script_inline() {
        let mut scenario = Scenario::quick_default();
        scenario.name = "a</script><b>".into();
        let result = crate::swarm::run_with_plans(
            &{
                let mut s = scenario.clone();
                s.ticks = 3;
                s
            },
            &crate::scenario::RunOptions {
                mode: crate::scenario::Mode::Distributed,
                optimizer: scenario.optimizer,
                seed: 1,
                threads: 1,
            },
            &[0, 2],
            &|_, _| {},
        );
        let html = page(&result, &scenario).unwrap();
        assert!(!html.contains("/*DATA*/") && !html.contains("/*SCRIPT*/"));
        // One `</script>` per script element: the name's did not end the data early.
        assert_eq!(html.matches("</script>").count(), 2);
        assert!(html.contains("a\\u003c/script>\\u003cb>"));
        for external in ["http://", "https://", "src=", "@import", "url("] {
            assert!(!html.contains(external), "{external} in the page");
        }
    }
}
