//! TOML input (job, scene and study files) into typed configurations, with errors that name
//! the failing key by its dotted path, its value as written and its line: `deposit.grains =
//! "many": invalid type: string "many", expected usize (line 7)` rather than the parser's bare
//! message, which names neither the table nor the key.

use crate::error::Error;
use serde::de::{DeserializeOwned, IntoDeserializer};

/// Deserialises `text`; an error is an input error on the failing key (syntax errors, which
/// have no key, are bad-file errors of `file`).
pub fn from_text<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, Error> {
    let de = toml::Deserializer::parse(text)
        .map_err(|e| Error::bad_file(file, with_line(e.message(), text, e.span())))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let inner_message = e.inner().message().to_string();
        let path = with_unknown_key(dotted(e.path()), &inner_message);
        let inner = e.into_inner();
        // The value as TOML prints it (parsed again only here, on the error path), else as
        // written at the error's span.
        let parsed: Option<toml::Table> = text.parse().ok();
        let value = (parsed
            .as_ref()
            .and_then(|t| lookup(t, &path))
            .map(|v| v.to_string()))
        .or_else(|| {
            inner
                .span()
                .and_then(|s| text.get(s))
                .map(|v| v.trim().to_string())
        });
        let why = with_line(&inner_message, text, inner.span());
        keyed(file, "", &path, value, why)
    })
}

/// Deserialises the table `[name]` of an already parsed file (no line numbers: the table
/// came from a file already read).
pub fn from_table<T: DeserializeOwned>(table: &toml::Table, name: &str) -> Result<T, Error> {
    serde_path_to_error::deserialize(table.clone().into_deserializer()).map_err(|e| {
        let why = e.inner().message().to_string();
        let path = with_unknown_key(dotted(e.path()), &why);
        let value = lookup(table, &path).map(|v| v.to_string());
        keyed(name, name, &path, value, why)
    })
}

/// The error for key `path` of table `prefix` (empty: top level): an input error naming
/// `prefix.path = value` when there is a key, else a bad-file error of `file`.
fn keyed(file: &str, prefix: &str, path: &str, value: Option<String>, why: String) -> Error {
    let field = match (prefix, path) {
        ("", "") => return Error::bad_file(file, why),
        ("", key) => key.to_string(),
        (table, "") => format!("[{table}]"),
        (table, key) => format!("{table}.{key}"),
    };
    Error::input(field, value.as_deref().unwrap_or("(table)"), why)
}

/// The path as dotted keys, empty at the top level (the crate prints `.` there).
fn dotted(path: &serde_path_to_error::Path) -> String {
    let p = path.to_string();
    if p == "." { String::new() } else { p }
}

/// `path` ending in the key an "unknown field `x`" message names (under `#[serde(flatten)]`
/// the path stops at the table).
fn with_unknown_key(path: String, message: &str) -> String {
    let Some(key) = message
        .strip_prefix("unknown field `")
        .and_then(|rest| rest.split('`').next())
    else {
        return path;
    };
    if path == key || path.ends_with(&format!(".{key}")) {
        path
    } else if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// The value at dotted `path` in `table`, if every key exists.
fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut keys = path.split('.');
    let mut v = table.get(keys.next()?)?;
    for k in keys {
        v = match v {
            toml::Value::Table(t) => t.get(k)?,
            toml::Value::Array(a) => a.get(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(v)
}

/// `message` with ` (line N)` of the span's start, when there is a span.
fn with_line(message: &str, text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(s) => {
            let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
            format!("{message} (line {line})")
        }
        None => message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        speed_m_s: f64,
    }

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        grains: usize,
        #[serde(default)]
        inner: Option<Inner>,
    }

    #[test]
    fn a_type_error_names_the_key_its_value_and_line() {
        let e = from_text::<Outer>("grains = 3\n[inner]\nspeed_m_s = \"fast\"\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("inner.speed_m_s = \"fast\""), "{e}");
        assert!(e.contains("expected f64") && e.contains("(line 3)"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }

    #[test]
    fn a_table_error_names_the_table_and_key() {
        let t: toml::Table = "speed_m_s = [1, 2]".parse().unwrap();
        let e = from_table::<Inner>(&t, "penetration")
            .unwrap_err()
            .to_string();
        assert!(e.contains("penetration.speed_m_s = [1, 2]"), "{e}");
        let t: toml::Table = "speed = 1.0".parse().unwrap();
        let e = from_table::<Inner>(&t, "penetration")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("penetration.speed = 1.0") && e.contains("unknown field `speed`"),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_key_joins_the_path_it_was_found_under() {
        let m = "unknown field `grainz`, expected one of `grains`";
        assert_eq!(with_unknown_key("deposit".into(), m), "deposit.grainz");
        assert_eq!(
            with_unknown_key("deposit.grainz".into(), m),
            "deposit.grainz"
        );
        assert_eq!(with_unknown_key(String::new(), m), "grainz");
        assert_eq!(
            with_unknown_key("deposit".into(), "invalid type"),
            "deposit"
        );
    }

    #[test]
    fn a_syntax_error_names_the_file_and_line() {
        let e = from_text::<Outer>("grains = 3\nx = = 2\n", "f.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("bad file f.toml") && e.contains("(line 2)"),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}
