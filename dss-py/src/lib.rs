//! `dss._dss`: the extension module under the Python package `dss` (python/dss). It holds
//! what needs Rust: a swarm run of a scenario (the `dss run` job, [`run`]) and single-agent MPC
//! of a built-in model ([`mpc::Mpc`]). The package turns their plain results (JSON text, CSV
//! text, nested lists) into Python objects and numpy arrays.
//!
//! Errors are Python exceptions with the CLI's messages: a bad scenario or override is a
//! `ValueError` reading as `dss run` prints it (file, line, key, message); a bad MPC setting a
//! `ValueError` with the core's `ConfigError`.

mod mpc;

use dss_host::scenario::{Mode, Override, RunOptions, Scenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A swarm run's outputs: `results.json` as text, the trajectories (per agent, per tick
/// `[x, y, z]`), and the telemetry as the text of `timeseries.csv` and `residuals.csv`.
type RunOutput = (String, Vec<Vec<[f64; 3]>>, String, String);

/// A run as the package asks for it: scenario text `src` (named `name` in errors),
/// `overrides` (dotted key, value as JSON text), `mode` ("distributed" or "centralized"),
/// `seed`, `threads`, and `paper` to run the method as published.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct RunRequest {
    src: String,
    name: String,
    overrides: Vec<(String, String)>,
    mode: String,
    seed: u64,
    threads: usize,
    paper: bool,
}

/// Runs a scenario ([`RunRequest`]); the GIL is released while it runs.
#[pyfunction]
fn run(py: Python<'_>, request: RunRequest) -> PyResult<RunOutput> {
    let RunRequest {
        src,
        name,
        overrides,
        mode,
        seed,
        threads,
        paper,
    } = request;
    let overrides = overrides
        .iter()
        .map(|(key, json)| override_of(key, json))
        .collect::<PyResult<Vec<_>>>()?;
    let mut scn = Scenario::parse_with(&name, &src, &overrides)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    if paper {
        scn.as_published();
    }
    let mode = mode_of(&mode)?;
    dss_host::swarm::runnable(&scn, mode).map_err(PyValueError::new_err)?;
    let max = dss_host::swarm::MAX_THREADS;
    if !(1..=max).contains(&threads) {
        return Err(PyValueError::new_err(format!(
            "threads: {threads}, expected 1 to {max}"
        )));
    }
    let options = RunOptions {
        mode,
        optimizer: scn.optimizer,
        seed,
        threads,
    };
    let result = py.detach(|| dss_host::swarm::run(&scn, &options, &|_, _| {}));
    let json = serde_json::to_string(&result).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut timeseries = Vec::new();
    let mut residuals = Vec::new();
    dss_host::telemetry::write_timeseries(&result, scn.system, &mut timeseries)
        .and_then(|()| dss_host::telemetry::write_residuals(&result, &mut residuals))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((
        json,
        result.trajectories,
        String::from_utf8_lossy(&timeseries).into_owned(),
        String::from_utf8_lossy(&residuals).into_owned(),
    ))
}

/// Scenario text of a table given as JSON (a Python dict), as TOML.
#[pyfunction]
fn toml_of_json(json: &str) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(json)
        .map_err(|e| PyValueError::new_err(format!("not a scenario table: {e}")))?;
    toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("not TOML: {e}")))
}

/// The built-in quick default scenario (`scenarios/quick-swap-4.toml`), as text.
#[pyfunction]
fn quick_default() -> &'static str {
    dss_host::scenario::QUICK_DEFAULT
}

/// An override of `key` by a value given as JSON text (TOML has no null: `None` removes it).
fn override_of(key: &str, json: &str) -> PyResult<Override> {
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(PyValueError::new_err(format!(
            "`{key}`: expected a dotted scenario key"
        )));
    }
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("{key}: {e}")))?;
    if value.is_null() {
        return Ok(Override::remove(key));
    }
    let value: toml::Value = serde_json::from_value(value)
        .map_err(|e| PyValueError::new_err(format!("{key}: not a TOML value: {e}")))?;
    Ok(Override::set(key, value))
}

/// The mode of its name, as scenario files and `results.json` write it.
fn mode_of(mode: &str) -> PyResult<Mode> {
    serde_json::from_value(serde_json::Value::from(mode)).map_err(|_| {
        PyValueError::new_err(format!(
            "mode: `{mode}`, expected distributed or centralized"
        ))
    })
}

/// The extension module.
#[pymodule]
fn _dss(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(quick_default, m)?)?;
    m.add_class::<mpc::Mpc>()?;
    Ok(())
}
