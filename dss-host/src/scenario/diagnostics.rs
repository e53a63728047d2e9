//! Diagnostics: a TOML reading error turned into a [`ScenarioError`] that names the file, the
//! dotted key and the line, from a light scan of the source text (table headers, the key of a
//! line, brackets left open).

use std::fmt;

/// A scenario file that cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// File name.
    pub file: String,
    /// Line (1-based), if known.
    pub line: Option<usize>,
    /// Key path.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// The 1-based line holding byte `at` of `src` (clamped to the text).
pub(super) fn line_at(src: &str, at: usize) -> usize {
    let at = at.min(src.len());
    src.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1
}

/// The dotted path of the table a line belongs to: the last `[table]` or `[[array]]` header at
/// or before line `line` (1-based), an array entry numbered `name[i]`, as the checks name keys.
fn table_path(src: &str, line: usize) -> String {
    let mut path = String::new();
    let mut entries: std::collections::HashMap<String, usize> = Default::default();
    for text in src.lines().take(line) {
        let t = text.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let i = entries.entry(name.clone()).or_insert(0);
            path = format!("{name}[{i}]");
            *i += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            path = name.trim().to_string();
        }
    }
    path
}

/// A bare key as written (quotes dropped).
fn bare(key: &str) -> String {
    key.trim().trim_matches('"').trim_matches('\'').to_string()
}

/// The key a TOML error at byte `at` is about: the key of its line (with the key inside an inline
/// table when the error points there), or the table of a header line.
fn key_at(src: &str, at: usize) -> String {
    let mut at = at.min(src.len());
    while !src.is_char_boundary(at) {
        at -= 1;
    }
    let line = line_at(src, at);
    let start = src[..at].rfind('\n').map_or(0, |i| i + 1);
    let text = src[start..].lines().next().unwrap_or("");
    let t = text.trim();
    if t.starts_with('[') {
        return bare(t.trim_start_matches('[').split(']').next().unwrap_or(""));
    }
    let Some((left, right)) = text.split_once('=') else {
        return String::new();
    };
    let mut key = bare(left);
    // Inside an inline table `k = { a = 1, b = 2 }`: the key of the entry `at` is in. On a
    // value, the key left of the last `=` before `at`; on a key (an unknown one), that key.
    let col = at.saturating_sub(start).min(text.len());
    let before = text.get(..col).unwrap_or(text);
    if before.len() > left.len() + 1 && right.trim_start().starts_with('{') {
        let entry = before.rfind(['{', ',']).map_or(0, |i| i + 1);
        let here = bare(text[entry..].split(['=', '}']).next().unwrap_or(""));
        let on_key = !before[entry..].contains('=')
            && !here.is_empty()
            && here
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if on_key {
            key = format!("{key}.{here}");
        } else if let Some(eq) = before.rfind('=').filter(|&eq| eq > left.len()) {
            let inner = before[..eq].rsplit(['{', ',']).next().unwrap_or("");
            if !inner.trim().is_empty() {
                key = format!("{key}.{}", bare(inner));
            }
        }
    }
    let table = table_path(src, line);
    if table.is_empty() {
        key
    } else {
        format!("{table}.{key}")
    }
}

/// Rewords a message of the TOML reader in the terms of the file (keys, integers, numbers).
fn reword(message: &str) -> String {
    let mut m = message.trim().replace('\n', "; ");
    for (from, to) in [
        ("expected i64", "expected an integer"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected struct", "expected a table"),
        ("wanted string or table", "invalid type, expected a string"),
        (", expected nothing", ""),
    ] {
        m = m.replace(from, to);
    }
    m
}

/// A TOML reading error (syntax, type, unknown or missing key) as a [`ScenarioError`]: the line
/// it points at and the dotted key.
pub(super) fn toml_error(file: &str, src: &str, e: &toml::de::Error) -> ScenarioError {
    let message = e.message();
    let span = e.span().unwrap_or(0..0);
    let error = |line: usize, key: String, message: String| ScenarioError {
        file: file.to_string(),
        line: Some(line),
        key,
        message,
    };
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|r| r.split('`').next())
    {
        // The span is the table that lacks the key.
        let has_keys = src.lines().any(|l| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
        if !has_keys {
            return error(
                1,
                field.to_string(),
                "required key is missing: the file is empty".into(),
            );
        }
        let line = line_at(src, span.start);
        let table = if src.as_bytes().get(span.start) == Some(&b'{') {
            // An inline table `k = { ... }`: the key it is the value of.
            key_at(src, span.start)
        } else {
            table_path(src, line)
        };
        let key = if table.is_empty() {
            field.to_string()
        } else {
            format!("{table}.{field}")
        };
        return error(line, key, "required key is missing".into());
    }
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (field, expected) = rest.split_once("`, ").unwrap_or((rest, ""));
        let field = field.trim_end_matches('`');
        // The key of the line, unless the unknown key sits inside an inline table on it.
        let mut key = key_at(src, span.start);
        if key.rsplit('.').next() != Some(field) {
            key = if key.is_empty() {
                field.to_string()
            } else {
                format!("{key}.{field}")
            };
        }
        return error(
            line_at(src, span.start),
            key,
            format!("unknown key ({})", reword(expected)),
        );
    }
    // A syntax error inside an array or inline table left open on an earlier line (a missing
    // `]` shows only where the next key starts): point at the line that opened it.
    if let Some(open) = unclosed_bracket(src, span.start) {
        let (opened, line) = (line_at(src, open), line_at(src, span.start));
        if opened < line {
            return error(
                opened,
                key_at(src, open),
                format!(
                    "{} (in the array or table opened on this line, not closed before line \
                     {line})",
                    reword(message)
                ),
            );
        }
    }
    error(
        line_at(src, span.start),
        key_at(src, span.start),
        reword(message),
    )
}

/// The byte offset of the outermost `[` or `{` still open at byte `at` (strings and comments
/// skipped), if any.
fn unclosed_bracket(src: &str, at: usize) -> Option<usize> {
    let mut open: Vec<usize> = Vec::new();
    let (mut string, mut comment, mut escape) = (None::<u8>, false, false);
    for (i, &b) in src.as_bytes().iter().enumerate().take(at) {
        if comment {
            comment = b != b'\n';
            continue;
        }
        if let Some(q) = string {
            if escape {
                escape = false;
            } else if b == b'\\' && q == b'"' {
                escape = true;
            } else if b == q || b == b'\n' {
                string = None;
            }
            continue;
        }
        match b {
            b'"' | b'\'' => string = Some(b),
            b'#' => comment = true,
            b'[' | b'{' => open.push(i),
            b']' | b'}' => {
                open.pop();
            }
            _ => {}
        }
    }
    open.first().copied()
}
