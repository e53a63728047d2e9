//! What the run subcommands show and write: the progress bar over ticks, the summary lines of
//! a result and its output files.

use super::Failure;
use crate::metrics::RunResult;
use crate::scenario::{RunOptions, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::Write;
use std::path::Path;

/// A progress bar over `ticks` ticks, with the elapsed time and the ETA.
pub(super) fn tick_bar(ticks: u32) -> ProgressBar {
    let bar = ProgressBar::new(ticks as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} ticks, {elapsed} elapsed, ETA {eta}")
            .expect("a valid template"),
    );
    bar
}

/// Runs the thread swarm on `scn` under a progress bar, cleared at the end, recording the
/// plans at `plan_ticks`.
pub(super) fn run_with_bar(scn: &Scenario, options: &RunOptions, plan_ticks: &[u32]) -> RunResult {
    let bar = tick_bar(scn.ticks);
    let progress = |done, _| bar.set_position(done as u64);
    let result = crate::swarm::run_with_plans(scn, options, plan_ticks, &progress);
    bar.finish_and_clear();
    result
}

/// Writes the output files of `result` into `out` and names them on `say`.
pub(super) fn write_outputs(
    result: &RunResult,
    scn: &Scenario,
    out: &Path,
    say: &mut dyn Write,
) -> Result<(), Failure> {
    result
        .write(scn, out)
        .map_err(|e| Failure::Input(format!("writing to {}: {e}", out.display())))?;
    let _ = writeln!(
        say,
        "outputs: {}/results.json, trajectories.csv, timeseries.csv, residuals.csv, trajectories.svg, trajectories.png, summary.svg, summary.png, replay.html",
        out.display()
    );
    Ok(())
}

/// Whether files can be created in `out` (made if missing): checked before a run, so that a
/// bad `--out` fails at once (exit code 2) rather than after the run.
pub(super) fn check_writable(out: &Path) -> Result<(), Failure> {
    let probe = out.join(".dss-write-check");
    std::fs::create_dir_all(out)
        .and_then(|()| std::fs::write(&probe, b""))
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| Failure::Input(format!("cannot write to --out {}: {e}", out.display())))
}

/// The summary lines of a run on `say`: outcome, radio counters, and the security counters
/// when an attack or a refusal happened.
pub(super) fn print_summary(r: &RunResult, say: &mut dyn Write) {
    let _ = writeln!(
        say,
        "completion {:.1} %, inter-agent collisions {}, obstacle collisions {}, trajectory cost {:.2}, wall time {:.1} s",
        r.completion_percent, r.inter_agent_collisions, r.obstacle_collisions, r.trajectory_cost, r.wall_time_s
    );
    let c = &r.radio;
    let _ = writeln!(
        say,
        "radio: {} messages, {} frames ({} bytes) sent, {} delivered, {} lost, {} duplicated ({} duplicate frames dropped), {} corrupted ({} rejected), {} other frames rejected, {} messages rejected",
        c.messages_sent,
        c.frames_sent,
        c.bytes_sent,
        c.delivered,
        c.lost,
        c.duplicated,
        c.duplicate_fragments,
        c.corrupted,
        c.rejected_corrupt,
        c.rejected_fragments,
        r.rejected_messages
    );
    if let Some(i) = &r.inbox {
        if i.rejected_auth + i.rejected_replay + i.rejected_duplicate + i.guard_full > 0
            || c.injected_forged + c.injected_replayed > 0
        {
            let _ = writeln!(
                say,
                "security: {} forged and {} replayed messages injected; refused {} for their MAC, {} as replays, {} as duplicates, {} for a full replay guard; {} stale",
                c.injected_forged,
                c.injected_replayed,
                i.rejected_auth,
                i.rejected_replay,
                i.rejected_duplicate,
                i.guard_full,
                i.stale
            );
        }
    }
    #[cfg(feature = "ipopt")]
    if let Some(c) = &r.ipopt {
        let _ = writeln!(say, "{}", crate::ipopt::summary_line(c));
    }
}
