//! `dss table`: the Table I runs ([`crate::table::run_plan`]), a line per run on stdout.

use super::report::check_writable;
use super::report::run_with_bar;
use super::{default_threads, load, shape_kind, threads_arg, Failure};
use crate::scenario::{Mode, ShapeKind};
use crate::table::{run_plan, write_summary_as, Done, Preset, SummaryFormat, TablePlan, TableRun};
use std::path::PathBuf;

/// Runs the paper's Table I (scenarios x presets x modes x optimizers x seeds).
///
/// Table I: runs scenarios x presets x modes x optimizers x seeds and writes one JSON per
/// run (its results.json) as OUT/<task>/<preset>-<mode>-<optimizer>-seed<k>.json, and
/// OUT/summary.csv with a line per JSON under OUT. A run whose JSON exists is not run
/// again (unless --force), so an interrupted table resumes. Centralised runs of scenarios
/// beyond that mode's limits, and method runs of scenarios without method keys (the same
/// run as the paper preset), are skipped with a note.
#[derive(clap::Args)]
pub struct TableArgs {
    /// Scenario files.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Optimizers to run.
    #[arg(long, value_parser = shape_kind(), num_args = 1.., default_values_t = [ShapeKind::Tsallis, ShapeKind::Cem, ShapeKind::Mppi])]
    pub optimizers: Vec<ShapeKind>,
    /// Modes to run.
    #[arg(long, value_enum, num_args = 1.., default_values_t = [Mode::Distributed, Mode::Centralized])]
    pub modes: Vec<Mode>,
    /// Seeds.
    #[arg(long, num_args = 1.., default_values_t = [1, 2, 3])]
    pub seeds: Vec<u64>,
    /// Presets: paper (the method as published, as `dss run --paper`) and method (the
    /// scenario as written).
    #[arg(long, value_enum, num_args = 1.., default_values_t = [Preset::Paper, Preset::Method])]
    pub presets: Vec<Preset>,
    /// Run again even if the run's JSON exists.
    #[arg(long)]
    pub force: bool,
    /// Worker threads per run, 1 to 256 (default: the machine's parallelism; results do not depend
    /// on it).
    #[arg(long, default_value_t = default_threads(), value_parser = threads_arg)]
    pub threads: usize,
    /// The summary's format: OUT/summary.csv is always written (from every JSON under OUT);
    /// md or json also writes OUT/summary.md or OUT/summary.json.
    #[arg(long, value_enum, default_value_t = SummaryFormat::Csv)]
    pub format: SummaryFormat,
    /// Output directory.
    #[arg(long, default_value = "results/table-i")]
    pub out: PathBuf,
}

impl TableArgs {
    /// Loads every scenario, then runs the plan, each run under a progress bar, and names the
    /// summary at the end.
    pub fn execute(self) -> Result<(), Failure> {
        let scenarios = self
            .scenarios
            .iter()
            .map(|path| load(Some(path), super::QUICK, &[]))
            .collect::<Result<Vec<_>, _>>()?;
        check_writable(&self.out)?;
        let plan = TablePlan {
            scenarios,
            presets: self.presets,
            modes: self.modes,
            optimizers: self.optimizers,
            seeds: self.seeds,
            threads: self.threads,
            force: self.force,
        };
        let total = plan.scenarios.len()
            * plan.presets.len()
            * plan.modes.len()
            * plan.optimizers.len()
            * plan.seeds.len();
        let mut k = 0;
        let mut each = |run: &TableRun, done: &Done| {
            k += 1;
            println!("[{k}/{total}] {}", run_line(run, done));
        };
        let written =
            |e: std::io::Error| Failure::Input(format!("writing to {}: {e}", self.out.display()));
        run_plan(&plan, &self.out, &|s, o| run_with_bar(s, o, &[]), &mut each).map_err(written)?;
        let summary = write_summary_as(&self.out, self.format).map_err(written)?;
        println!("summary: {}", summary.display());
        Ok(())
    }
}

/// What a run of the plan was and what became of it.
fn run_line(run: &TableRun, done: &Done) -> String {
    let o = &run.options;
    let what = format!(
        "{} {} {} {} seed {}",
        run.scenario.name,
        run.preset.name(),
        o.mode.name(),
        o.optimizer.name(),
        o.seed
    );
    match done {
        Done::Ran(r) => format!(
            "{what}: completion {:.1} %, collisions {} / {}, cost {:.2}, {:.1} s",
            r.completion_percent,
            r.inter_agent_collisions,
            r.obstacle_collisions,
            r.trajectory_cost,
            r.wall_time_s
        ),
        Done::Kept => format!("{what}: kept {}", run.path.display()),
        Done::Skipped(why) => format!("{what}: skipped ({why})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{parse, refused};

    #[test]
    fn defaults() {
        let a: TableArgs = parse("dss table a.toml b.toml");
        assert_eq!(
            a.scenarios,
            [PathBuf::from("a.toml"), PathBuf::from("b.toml")]
        );
        assert_eq!(
            a.optimizers,
            [ShapeKind::Tsallis, ShapeKind::Cem, ShapeKind::Mppi]
        );
        assert_eq!(a.modes, [Mode::Distributed, Mode::Centralized]);
        assert_eq!(a.seeds, [1, 2, 3]);
        assert_eq!(a.presets, [Preset::Paper, Preset::Method]);
        assert_eq!((a.force, a.threads), (false, default_threads()));
        assert_eq!(a.format, SummaryFormat::Csv);
        assert_eq!(a.out, PathBuf::from("results/table-i"));
    }

    #[test]
    fn lists_and_a_required_scenario() {
        let line = "dss table a.toml --optimizers mppi cem-soft --seeds 4";
        let a: TableArgs = parse(&format!("{line} --modes centralized --presets method"));
        assert_eq!(a.optimizers, [ShapeKind::Mppi, ShapeKind::CemSoft]);
        assert_eq!(a.seeds, [4]);
        assert_eq!(a.modes, [Mode::Centralized]);
        assert_eq!(a.presets, [Preset::Method]);
        let a: TableArgs = parse("dss table a.toml --format md");
        assert_eq!(a.format, SummaryFormat::Md);
        assert!(refused("dss table a.toml --format xml"));
        assert!(refused("dss table"));
    }
}
