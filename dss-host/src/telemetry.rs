//! The telemetry of a run (docs/outputs.md): `timeseries.csv`, one row per agent and step with
//! its state, control, stage cost, distances, solver status and the tick's wall time; the same
//! rows as JSON lines (`dss run --jsonl`); and `residuals.csv`, the swarm's ADMM residuals per
//! tick and round. Numbers are printed as the `f32` or `f64` they are, in the shortest form
//! that reads back to the same value.

use crate::metrics::RunResult;
use crate::scenario::System;
use crate::series::AgentTick;
use std::io::{self, Write};

/// The state components of `system`, as column names with their units.
pub fn state_columns(system: System) -> &'static [&'static str] {
    match system {
        System::Unicycle => &["px_m", "py_m", "theta_rad"],
        System::Dubins => &["px_m", "py_m", "theta_rad", "v_m_s"],
        System::Quadcopter => &[
            "px_m",
            "py_m",
            "pz_m",
            "vx_m_s",
            "vy_m_s",
            "vz_m_s",
            "phi_rad",
            "theta_rad",
            "psi_rad",
            "dphi_rad_s",
            "dtheta_rad_s",
            "dpsi_rad_s",
        ],
    }
}

/// The control components of `system`, as column names with their units.
pub fn control_columns(system: System) -> &'static [&'static str] {
    match system {
        System::Unicycle => &["u_v_m_s", "u_omega_rad_s"],
        System::Dubins => &["u_omega_rad_s", "u_a_m_s2"],
        System::Quadcopter => &["u_f_n", "u_aphi_rad_s2", "u_atheta_rad_s2", "u_apsi_rad_s2"],
    }
}

/// The columns of `timeseries.csv` (and the keys of a JSON line) for `system`.
pub fn columns(system: System) -> Vec<&'static str> {
    let mut c = vec!["agent", "tick", "up"];
    c.extend(state_columns(system));
    c.extend(control_columns(system));
    c.extend([
        "stage_cost",
        "goal_distance_m",
        "nearest_m",
        "ss_best_cost",
        "ss_rejected_samples",
        "ss_skipped_iterations",
        "tick_wall_s",
    ]);
    c
}

/// `v` as the shortest text that reads back as it: an `f32`'s shortest form when `v` holds an
/// `f32` exactly (the agents' numbers, widened for the metrics), else the `f64`'s.
pub(crate) fn number_text(v: f64) -> String {
    let narrow = v as f32;
    if narrow as f64 == v {
        narrow.to_string()
    } else {
        v.to_string()
    }
}

/// One value of a row.
#[derive(Clone, Copy)]
enum Cell {
    Int(u64),
    Bool(bool),
    F32(f32),
    F64(f64),
    /// No value (an agent alone has no nearest neighbour, a down agent no solver status).
    Empty,
}

impl Cell {
    /// As a CSV cell: the shortest round-trip form; empty for no value.
    fn csv(self) -> String {
        match self {
            Cell::Int(v) => v.to_string(),
            Cell::Bool(v) => (v as u8).to_string(),
            Cell::F32(v) => v.to_string(),
            Cell::F64(v) => v.to_string(),
            Cell::Empty => String::new(),
        }
    }

    /// As a JSON value: `null` for no value and for a non-finite number.
    fn json(self) -> String {
        match self {
            Cell::Bool(v) => v.to_string(),
            Cell::F32(v) if !v.is_finite() => "null".into(),
            Cell::F64(v) if !v.is_finite() => "null".into(),
            Cell::Empty => "null".into(),
            other => other.csv(),
        }
    }
}

/// The cells of agent `agent`'s row at `tick`, in [`columns`] order.
fn cells(agent: usize, tick: usize, row: &AgentTick, wall_s: Option<f64>) -> Vec<Cell> {
    let mut c = vec![
        Cell::Int(agent as u64),
        Cell::Int(tick as u64),
        Cell::Bool(row.up),
    ];
    c.extend(row.state.iter().map(|&v| Cell::F32(v)));
    c.extend(row.control.iter().map(|&v| Cell::F32(v)));
    let ss = row.ss;
    c.extend([
        Cell::F32(row.stage_cost),
        Cell::F64(row.goal_distance_m),
        row.nearest_m.map_or(Cell::Empty, Cell::F64),
        ss.and_then(|s| s.best_cost).map_or(Cell::Empty, Cell::F32),
        ss.map_or(Cell::Empty, |s| Cell::Int(s.rejected_samples as u64)),
        ss.map_or(Cell::Empty, |s| Cell::Int(s.skipped_iterations as u64)),
        wall_s.map_or(Cell::Empty, Cell::F64),
    ]);
    c
}

/// Every row of `result`, tick by tick and agent by agent within a tick.
fn rows(result: &RunResult) -> impl Iterator<Item = Vec<Cell>> + '_ {
    let s = &result.series;
    s.agents.iter().enumerate().flat_map(move |(t, agents)| {
        let wall = s.tick_wall_s.get(t).copied();
        agents
            .iter()
            .enumerate()
            .map(move |(a, row)| cells(a, t, row, wall))
    })
}

/// `timeseries.csv` of `result` (a run of `system`) into `w`.
pub fn write_timeseries(result: &RunResult, system: System, w: &mut impl Write) -> io::Result<()> {
    writeln!(w, "{}", columns(system).join(","))?;
    for row in rows(result) {
        let line: Vec<String> = row.into_iter().map(Cell::csv).collect();
        writeln!(w, "{}", line.join(","))?;
    }
    Ok(())
}

/// The rows of `timeseries.csv` as JSON lines into `w`, each an object keyed by the column
/// names with `seed` first (so that the lines of several seeds can share a stream).
pub fn write_jsonl(result: &RunResult, system: System, w: &mut impl Write) -> io::Result<()> {
    let names = columns(system);
    for row in rows(result) {
        let fields: Vec<String> = names
            .iter()
            .zip(row)
            .map(|(n, c)| format!("\"{n}\":{}", c.json()))
            .collect();
        writeln!(w, "{{\"seed\":{},{}}}", result.seed, fields.join(","))?;
    }
    Ok(())
}

/// The columns of `residuals.csv`.
pub const RESIDUAL_COLUMNS: &str =
    "tick,round,primal_states,primal_controls,dual_states,dual_controls";

/// `residuals.csv` of `result` into `w`: per tick and ADMM round, the swarm's residuals
/// ([`crate::series::RoundResidual::norms`]); the header only without ADMM (centralised mode,
/// firmware swarm).
pub fn write_residuals(result: &RunResult, w: &mut impl Write) -> io::Result<()> {
    writeln!(w, "{RESIDUAL_COLUMNS}")?;
    for (t, rounds) in result.series.residuals.iter().enumerate() {
        for (r, residual) in rounds.iter().enumerate() {
            let [ps, pc, ds, dc] = residual.norms();
            writeln!(w, "{t},{r},{ps},{pc},{ds},{dc}")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_system_has_a_column_per_state_and_control() {
        for system in System::ALL {
            let (nx, nu) = system.dims();
            assert_eq!(state_columns(system).len(), nx);
            assert_eq!(control_columns(system).len(), nu);
            let c = columns(system);
            let unique: std::collections::HashSet<_> = c.iter().collect();
            assert_eq!(unique.len(), c.len(), "{system}: {c:?}");
        }
    }

    #[test]
    fn cells_print_the_shortest_round_trip_and_json_has_no_bare_non_numbers() {
        assert_eq!(Cell::F32(0.1).csv(), "0.1");
        assert_eq!(Cell::F64(0.1f32 as f64).csv(), "0.10000000149011612");
        assert_eq!(Cell::Bool(true).csv(), "1");
        assert_eq!(Cell::Empty.csv(), "");
        assert_eq!(Cell::F32(f32::NAN).json(), "null");
        assert_eq!(Cell::F64(f64::INFINITY).json(), "null");
        assert_eq!(Cell::Bool(false).json(), "false");
        assert_eq!(Cell::Int(7).json(), "7");
    }

    #[test]
    fn numbers_print_as_the_f32_they_hold() {
        assert_eq!(number_text(0.1f32 as f64), "0.1");
        assert_eq!(number_text(-1.5), "-1.5");
        assert_eq!(
            number_text(0.1),
            "0.1",
            "0.1 f64 is not an f32: printed as itself"
        );
        assert_eq!(number_text(1.0 / 3.0), "0.3333333333333333");
        for v in [0.1f32, 1.0607, -2.0417, 1e-7, 123456.79] {
            assert_eq!(number_text(v as f64).parse::<f32>().unwrap(), v);
        }
    }
}
