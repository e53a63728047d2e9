//! Table I runs (`dss table`): scenarios x presets x modes x optimizers x seeds, one JSON per
//! run under `OUT/<task>/<preset>-<mode>-<optimizer>-seed<k>.json` (the run's `results.json`)
//! and one `OUT/summary.csv` with a line per JSON found under `OUT`.
//!
//! A run whose JSON exists is not run again (unless forced), so an interrupted table resumes
//! where it stopped; the summary is rebuilt from every JSON there, whichever invocation wrote
//! it. Runs are deterministic and do not depend on the thread count (only `wall_time_s` moves).

use crate::metrics::RunResult;
use crate::scenario::{Mode, RunOptions, Scenario, ShapeKind, MAX_AGENTS_CENTRALIZED};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Which form of the method a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The method as published ([`Scenario::as_published`], `dss run --paper`).
    Paper,
    /// The scenario as written (its method keys on).
    Method,
}

impl Preset {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Method => "method",
        }
    }
}

/// What to run.
pub struct TablePlan {
    /// Scenarios, loaded.
    pub scenarios: Vec<Scenario>,
    /// Presets.
    pub presets: Vec<Preset>,
    /// Modes.
    pub modes: Vec<Mode>,
    /// Optimizers.
    pub optimizers: Vec<ShapeKind>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Worker threads per run.
    pub threads: usize,
    /// Run again even when the JSON exists.
    pub force: bool,
}

/// One run of a plan.
pub struct TableRun<'a> {
    /// The scenario with the preset applied.
    pub scenario: &'a Scenario,
    /// Its preset.
    pub preset: Preset,
    /// Mode, optimizer, seed, threads.
    pub options: RunOptions,
    /// Where its JSON goes.
    pub path: PathBuf,
}

/// What became of a run of the plan.
pub enum Done {
    /// Run now, with its result.
    Ran(Box<RunResult>),
    /// Its JSON was there already.
    Kept,
    /// Not run: the reason.
    Skipped(String),
}

/// The JSON file of a run under `out`.
pub fn run_path(out: &Path, task: &str, preset: Preset, options: &RunOptions) -> PathBuf {
    out.join(task).join(format!(
        "{}-{}-{}-seed{}.json",
        preset.name(),
        options.mode.name(),
        options.optimizer.name(),
        options.seed
    ))
}

/// Why `run` of `scenario` cannot go (the centralised mode's limits), if it cannot.
pub fn unsupported(scenario: &Scenario, mode: Mode) -> Option<String> {
    if mode != Mode::Centralized {
        return None;
    }
    if !scenario.faults.is_empty() {
        return Some("agent faults need the distributed mode".into());
    }
    (scenario.agents.len() > MAX_AGENTS_CENTRALIZED).then(|| {
        format!(
            "the centralized mode holds at most {MAX_AGENTS_CENTRALIZED} agents, {} has {}",
            scenario.name,
            scenario.agents.len()
        )
    })
}

/// Runs the plan in order (scenario, preset, mode, optimizer, seed), writing each JSON as its
/// run ends; `each` hears every run with its outcome, `runner` runs one. Then rewrites
/// `out/summary.csv`. A method preset of a scenario without method keys is the paper run, and
/// is skipped when the paper preset is in the plan.
pub fn run_plan(
    plan: &TablePlan,
    out: &Path,
    runner: &dyn Fn(&Scenario, &RunOptions) -> RunResult,
    each: &mut dyn FnMut(&TableRun, &Done),
) -> std::io::Result<()> {
    for base in &plan.scenarios {
        for &preset in &plan.presets {
            let mut scenario = base.clone();
            if preset == Preset::Paper {
                scenario.as_published();
            }
            let same_as_paper = preset == Preset::Method
                && !base.has_method_keys()
                && plan.presets.contains(&Preset::Paper);
            for &mode in &plan.modes {
                for &optimizer in &plan.optimizers {
                    for &seed in &plan.seeds {
                        let options = RunOptions {
                            mode,
                            optimizer,
                            seed,
                            threads: plan.threads.max(1),
                        };
                        let path = run_path(out, &scenario.name, preset, &options);
                        let run = TableRun {
                            scenario: &scenario,
                            preset,
                            options,
                            path,
                        };
                        let done = if same_as_paper {
                            Done::Skipped("no method keys: the same run as the paper preset".into())
                        } else if let Some(why) = unsupported(&scenario, mode) {
                            Done::Skipped(why)
                        } else if run.path.exists() && !plan.force {
                            Done::Kept
                        } else {
                            let result = runner(&scenario, &run.options);
                            write_json(&result, &run.path)?;
                            Done::Ran(Box::new(result))
                        };
                        each(&run, &done);
                    }
                }
            }
        }
    }
    write_summary(out)
}

/// Writes `result` (its `results.json`) to `path`, through a temporary file so that an
/// interrupted write leaves no JSON that a resumed table would keep.
pub fn write_json(result: &RunResult, path: &Path) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let json = serde_json::to_string_pretty(result).map_err(std::io::Error::other)?;
    let partial = path.with_extension("json.partial");
    std::fs::write(&partial, json + "\n")?;
    std::fs::rename(&partial, path)
}

/// The columns of `summary.csv`.
pub const SUMMARY_COLUMNS: &[&str] = &[
    "task",
    "preset",
    "mode",
    "optimizer",
    "seed",
    "agents",
    "ticks",
    "completion_percent",
    "inter_agent_collisions",
    "obstacle_collisions",
    "trajectory_cost",
    "wall_time_s",
    "min_separation_agents_m",
    "min_separation_obstacles_m",
    "last_arrival_tick",
    "skipped_iterations",
    "rejected_samples",
    "failed_solves",
    "best_in_collision",
    "dropped_copies",
    "method_keys",
    "program_version",
];

/// The file format of a summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SummaryFormat {
    /// `summary.csv`: a header line of [`SUMMARY_COLUMNS`], a line per run.
    Csv,
    /// `summary.md`: the same as a markdown table.
    Md,
    /// `summary.json`: an array with an object per run, keyed by the columns (numbers and
    /// booleans as such, `null` for an empty cell).
    Json,
}

impl SummaryFormat {
    /// The file's extension.
    pub fn extension(self) -> &'static str {
        match self {
            SummaryFormat::Csv => "csv",
            SummaryFormat::Md => "md",
            SummaryFormat::Json => "json",
        }
    }

    /// The text of the summary of `rows`.
    fn render(self, rows: &[Vec<String>]) -> String {
        match self {
            SummaryFormat::Csv => {
                let mut csv = SUMMARY_COLUMNS.join(",") + "\n";
                for r in rows {
                    csv += &r.join(",");
                    csv += "\n";
                }
                csv
            }
            SummaryFormat::Md => {
                let line = |cells: &[&str]| format!("| {} |\n", cells.join(" | "));
                let mut md = line(SUMMARY_COLUMNS);
                md += &line(&vec!["---"; SUMMARY_COLUMNS.len()]);
                for r in rows {
                    md += &line(&r.iter().map(String::as_str).collect::<Vec<_>>());
                }
                md
            }
            SummaryFormat::Json => {
                let typed = |cell: &str| match cell {
                    "" => Value::Null,
                    _ => serde_json::from_str::<Value>(cell)
                        .ok()
                        .filter(|v| v.is_number() || v.is_boolean())
                        .unwrap_or_else(|| Value::String(cell.to_string())),
                };
                let runs: Vec<Value> = rows
                    .iter()
                    .map(|r| {
                        let fields = SUMMARY_COLUMNS.iter().zip(r);
                        Value::Object(fields.map(|(k, c)| (k.to_string(), typed(c))).collect())
                    })
                    .collect();
                serde_json::to_string_pretty(&runs).expect("JSON values") + "\n"
            }
        }
    }
}

/// Rewrites `out/summary.csv` from every `out/<task>/*.json`, one line per run, sorted by
/// task, preset, mode, optimizer and seed.
pub fn write_summary(out: &Path) -> std::io::Result<()> {
    write_summary_as(out, SummaryFormat::Csv).map(drop)
}

/// Rewrites `out/summary.<csv|md|json>` in `format` from every `out/<task>/*.json` (as
/// [`write_summary`]); returns its path.
pub fn write_summary_as(out: &Path, format: SummaryFormat) -> std::io::Result<PathBuf> {
    let mut rows = Vec::new();
    if out.is_dir() {
        for task in std::fs::read_dir(out)? {
            let task = task?.path();
            if !task.is_dir() {
                continue;
            }
            for file in std::fs::read_dir(&task)? {
                let file = file?.path();
                if file.extension().is_some_and(|e| e == "json") {
                    let text = std::fs::read_to_string(&file)?;
                    let v: Value = serde_json::from_str(&text)
                        .map_err(|e| std::io::Error::other(format!("{}: {e}", file.display())))?;
                    rows.push(summary_row(&v));
                }
            }
        }
    }
    rows.sort_by(|a, b| row_key(a).cmp(&row_key(b)));
    std::fs::create_dir_all(out)?;
    let path = out.join(format!("summary.{}", format.extension()));
    std::fs::write(&path, format.render(&rows))?;
    Ok(path)
}

/// The sort key of a summary row: task, preset, mode, optimizer, then the seed as a number.
fn row_key(r: &[String]) -> (&str, &str, &str, &str, u64) {
    (&r[0], &r[1], &r[2], &r[3], r[4].parse().unwrap_or(u64::MAX))
}

/// One `summary.csv` line from a run's JSON (an empty cell where the JSON has no value).
fn summary_row(v: &Value) -> Vec<String> {
    let text = |v: &Value| match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let agents = v["per_agent"].as_array().map_or(&[][..], Vec::as_slice);
    let least = |key: &str| {
        agents
            .iter()
            .filter_map(|a| a[key].as_f64())
            .reduce(f64::min)
            .map_or(String::new(), |m| m.to_string())
    };
    let last_arrival = agents
        .iter()
        .map(|a| a["arrival_tick"].as_u64())
        .collect::<Option<Vec<_>>>()
        .and_then(|t| t.into_iter().max())
        .map_or(String::new(), |t| t.to_string());
    let ss = |key: &str| text(&v["ss"][key]);
    let dropped = agents
        .iter()
        .map(|a| a["dropped_copies"].as_u64())
        .sum::<Option<u64>>()
        .map_or(String::new(), |d| d.to_string());
    let s = &v["settings"];
    let mut row = vec![text(&v["scenario"]), text(&s["preset"])];
    // The columns from `mode` to `wall_time_s` are keys of the run's JSON.
    row.extend(SUMMARY_COLUMNS[2..12].iter().map(|key| text(&v[*key])));
    row.extend([
        least("min_separation_agents_m"),
        least("min_separation_obstacles_m"),
        last_arrival,
        ss("skipped_iterations"),
        ss("rejected_samples"),
        ss("failed_solves"),
        ss("best_in_collision"),
        dropped,
        text(&s["method_keys"]),
        text(&v["program_version"]),
    ]);
    row
}
