//! Overrides of scenario keys (`dss run --set key=value`, and the options that stand for a key,
//! such as `--ticks`): applied to the file's TOML document before the scenario is built, so
//! that an overridden value goes through the same checks, with the same messages, as one
//! written in the file.

use super::diagnostics::ScenarioError;
use super::{validation, Scenario};
use toml::{Table, Value};

/// One key of the scenario set to a value (`None`: the key removed, as if not written).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted path: tables by key, array entries by index (`radio.loss`, `agents.0.start`).
    pub key: String,
    /// The new value.
    pub value: Option<Value>,
}

impl Override {
    /// `key` set to `value`.
    pub fn set(key: &str, value: impl Into<Value>) -> Self {
        Override {
            key: key.to_string(),
            value: Some(value.into()),
        }
    }

    /// `key` removed.
    pub fn remove(key: &str) -> Self {
        Override {
            key: key.to_string(),
            value: None,
        }
    }

    /// Reads `key=value`: the value in TOML syntax (`0.1`, `true`, `[1.0, 2.0]`,
    /// `{ tsallis = 40, cem = 40, mppi = 50 }`, `"text"`), or else taken as a string
    /// (`optimizer=cem`).
    pub fn parse(arg: &str) -> Result<Self, String> {
        let (key, text) = arg
            .split_once('=')
            .ok_or_else(|| format!("`{arg}`: expected key=value"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("`{arg}`: expected a dotted key before `=`"));
        }
        let text = text.trim();
        let value = format!("v = {text}")
            .parse::<Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| Value::String(text.to_string()));
        Ok(Override::set(key, value))
    }

    /// As the command line writes it.
    fn shown(&self) -> String {
        match &self.value {
            Some(v) => format!("{}={v}", self.key),
            None => format!("{} removed", self.key),
        }
    }

    /// Applies it to `doc`; tables on the way are made as needed.
    fn apply(&self, doc: &mut Table) -> Result<(), String> {
        let parts: Vec<&str> = self.key.split('.').collect();
        let (last, path) = parts.split_last().expect("a non-empty key");
        let mut here = Slot::Table(doc);
        for (k, part) in path.iter().enumerate() {
            let at = parts[..=k].join(".");
            here = here.child(part, &at)?;
        }
        here.put(last, self.value.clone(), &self.key)
    }
}

/// Where a key goes: in a table, or in an array (by index).
enum Slot<'a> {
    Table(&'a mut Table),
    Array(&'a mut Vec<Value>),
}

impl<'a> Slot<'a> {
    /// The table or array at `part` (`at`: the dotted path to it, for errors).
    fn child(self, part: &str, at: &str) -> Result<Slot<'a>, String> {
        let value = match self {
            Slot::Table(t) => t
                .entry(part.to_string())
                .or_insert_with(|| Value::Table(Table::new())),
            Slot::Array(a) => {
                let len = a.len();
                index(part, len)
                    .and_then(|i| a.get_mut(i))
                    .ok_or_else(|| format!("`{at}`: no entry {part} (the array has {len})"))?
            }
        };
        match value {
            Value::Table(t) => Ok(Slot::Table(t)),
            Value::Array(a) => Ok(Slot::Array(a)),
            _ => Err(format!("`{at}` is a value, not a table or an array")),
        }
    }

    /// Sets (or removes) `part` to `value`.
    fn put(self, part: &str, value: Option<Value>, key: &str) -> Result<(), String> {
        match (self, value) {
            (Slot::Table(t), Some(v)) => {
                t.insert(part.to_string(), v);
            }
            (Slot::Table(t), None) => {
                t.remove(part);
            }
            (Slot::Array(a), value) => {
                let len = a.len();
                let i = index(part, len)
                    .ok_or_else(|| format!("`{key}`: no entry {part} (the array has {len})"))?;
                match value {
                    Some(v) => a[i] = v,
                    None => {
                        a.remove(i);
                    }
                }
            }
        }
        Ok(())
    }
}

/// `part` as an index below `len`.
fn index(part: &str, len: usize) -> Option<usize> {
    part.parse::<usize>().ok().filter(|&i| i < len)
}

/// Parses and validates scenario text with `overrides` applied; `file` names it in errors.
/// The text is checked as written first (an error there names its line); an error after the
/// overrides names the file with the overrides and the key, without a line.
pub(super) fn parse_with(
    file: &str,
    src: &str,
    overrides: &[Override],
) -> Result<Scenario, ScenarioError> {
    let scenario = validation::validate(file, src)?;
    if overrides.is_empty() {
        return Ok(scenario);
    }
    let shown: Vec<String> = overrides.iter().map(Override::shown).collect();
    let label = format!("{file} with {}", shown.join(", "));
    let mut doc = scenario.document;
    for o in overrides {
        o.apply(&mut doc).map_err(|message| ScenarioError {
            file: label.clone(),
            line: None,
            key: String::new(),
            message,
        })?;
    }
    let text = toml::to_string(&doc).map_err(|e| ScenarioError {
        file: label.clone(),
        line: None,
        key: String::new(),
        message: e.to_string(),
    })?;
    validation::validate(&label, &text).map_err(|e| ScenarioError { line: None, ..e })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::QUICK_DEFAULT;

    fn with(overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        parse_with("q.toml", QUICK_DEFAULT, overrides)
    }

    #[test]
    fn values_are_read_as_toml_or_else_as_text() {
        let o = |s: &str| Override::parse(s).unwrap().value.unwrap();
        assert_eq!(o("radio.loss=0.1"), Value::Float(0.1));
        assert_eq!(o("ticks = 12"), Value::Integer(12));
        assert_eq!(o("avoid_globals=true"), Value::Boolean(true));
        assert_eq!(o("search.optimizer=cem"), Value::String("cem".into()));
        assert_eq!(o("name=\"a b\""), Value::String("a b".into()));
        assert!(matches!(o("cost.q=[1, 2, 0]"), Value::Array(a) if a.len() == 3));
        assert!(Override::parse("ticks").is_err());
        assert!(Override::parse("radio..loss=1").is_err());
        assert!(Override::parse("=1").is_err());
    }

    #[test]
    fn overrides_reach_the_scenario_through_the_checks_of_the_file() {
        let s = with(&[
            Override::parse("ticks=7").unwrap(),
            Override::parse("radio.loss=0.25").unwrap(),
            Override::parse("agents.1.goal=[0.5, 0.5, 0.0]").unwrap(),
        ])
        .unwrap();
        assert_eq!((s.ticks, s.radio.loss), (7, 0.25));
        assert_eq!(s.agents[1].goal, vec![0.5, 0.5, 0.0]);
        assert_eq!(s.document["ticks"].as_integer(), Some(7));
        let base = Scenario::parse("q.toml", QUICK_DEFAULT).unwrap();
        assert_eq!(with(&[]).unwrap(), base);
    }

    #[test]
    fn a_bad_override_gives_the_message_the_file_would() {
        let by_set = with(&[Override::parse("radio.loss=2").unwrap()]).unwrap_err();
        let src = format!("{QUICK_DEFAULT}\n[radio]\nloss = 2.0\n");
        let in_file = Scenario::parse("q.toml", &src).unwrap_err();
        assert_eq!(
            (&by_set.key, &by_set.message),
            (&in_file.key, &in_file.message)
        );
        assert_eq!(by_set.line, None);
        assert!(by_set.file.starts_with("q.toml with radio.loss=2"));
        let unknown = with(&[Override::parse("radio.los=0.1").unwrap()]).unwrap_err();
        assert_eq!(unknown.key, "radio.los");
        assert!(unknown.message.starts_with("unknown key"), "{unknown}");
        let e = with(&[Override::parse("ticks.x=1").unwrap()]).unwrap_err();
        assert!(e.message.contains("`ticks` is a value"), "{e}");
        let e = with(&[Override::parse("agents.9.goal=[0, 0, 0]").unwrap()]).unwrap_err();
        assert!(e.message.contains("no entry 9"), "{e}");
    }
}
