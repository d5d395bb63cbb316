//! The one loader of the simulator's TOML data files (profiles, scenarios): built-in by name,
//! from a file, from text, or "name or path", each validated, with errors that say which file
//! and where. A file may start from a built-in of its kind with `extends = "<name>"` and
//! override only what differs (e.g. `sim/profiles/rig-noisy.toml` is the rig plus noise).

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::SimError;

/// A kind of data file with built-ins compiled into the binary.
pub(crate) trait DataFile: DeserializeOwned {
    /// "profile" or "scenario", for messages.
    const KIND: &'static str;
    /// The built-ins' names (each equal to the file's `name` field), in listing order.
    const NAMES: &'static [&'static str];
    /// The built-ins' TOML texts, in the order of [`DataFile::NAMES`].
    const TEXTS: &'static [&'static str];
    /// Check every value; the error names the field, the value and what is accepted.
    fn validate(&self) -> Result<(), SimError>;
}

/// Names and texts of built-in data files from one list of names:
/// `builtins!("profiles": "paper", "rig")` gives `(&[names], &[include_str!(…/name.toml)])`.
macro_rules! builtins {
    ($dir:literal: $($name:literal),+ $(,)?) => {
        (
            &[$($name),+],
            &[$(include_str!(concat!("../", $dir, "/", $name, ".toml"))),+],
        )
    };
}
pub(crate) use builtins;

/// How many `extends` a file may chain (a loop is refused, not followed forever).
const MAX_EXTENDS: usize = 4;

/// The built-in called `name`.
pub(crate) fn builtin<T: DataFile>(name: &str) -> Result<T, SimError> {
    parse(
        builtin_text::<T>(name)?,
        &format!("builtin {} {name}", T::KIND),
    )
}

/// Load and validate a data file.
pub(crate) fn load<T: DataFile>(path: &Path) -> Result<T, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

/// A built-in name if it is one, otherwise a path to a TOML file. Anything that looks like a
/// path is read as one, so a typo in a path reports the missing file rather than an unknown
/// built-in.
pub(crate) fn resolve<T: DataFile>(name_or_path: &str) -> Result<T, SimError> {
    if T::NAMES.contains(&name_or_path) {
        return builtin(name_or_path);
    }
    let looks_like_path = Path::new(name_or_path).exists()
        || name_or_path.ends_with(".toml")
        || name_or_path.contains('/');
    if looks_like_path {
        return load(Path::new(name_or_path));
    }
    Err(unknown::<T>(name_or_path))
}

/// Parse and validate `text`, naming `origin` (a path, `builtin <kind> <name>` or `<string>`)
/// in any error.
pub(crate) fn parse<T: DataFile>(text: &str, origin: &str) -> Result<T, SimError> {
    let toml_err = |e: toml::de::Error| SimError::Toml {
        origin: origin.to_string(),
        // The parser's message already shows the line, column and offending text.
        message: e.to_string().trim_end().to_string(),
    };
    let table: toml::Table = toml::from_str(text).map_err(toml_err)?;
    let value: T = if table.contains_key("extends") {
        let merged = resolve_extends::<T>(table, origin, 0)?;
        merged.try_into().map_err(toml_err)?
    } else {
        // Straight from the text, so errors keep their line and column.
        toml::from_str(text).map_err(toml_err)?
    };
    value.validate().map_err(|e| e.in_origin(origin))?;
    Ok(value)
}

/// `table` with its `extends` chain applied: the base's values, overridden key by key (tables
/// merged recursively, arrays and values replaced) by the file's own.
fn resolve_extends<T: DataFile>(
    mut table: toml::Table,
    origin: &str,
    depth: usize,
) -> Result<toml::Table, SimError> {
    let Some(base) = table.remove("extends") else {
        return Ok(table);
    };
    let invalid = |value: String, accepted: String| SimError::Invalid {
        owner: origin.to_string(),
        field: "extends".into(),
        value,
        accepted,
    };
    let Some(name) = base.as_str() else {
        return Err(invalid(
            base.to_string(),
            format!("the name of a built-in {}", T::KIND),
        ));
    };
    if depth >= MAX_EXTENDS {
        return Err(invalid(
            name.to_string(),
            format!("at most {MAX_EXTENDS} levels of extends"),
        ));
    }
    let text = builtin_text::<T>(name)
        .map_err(|_| invalid(name.to_string(), format!("one of {}", T::NAMES.join(", "))))?;
    let base_table: toml::Table = toml::from_str(text).map_err(|e| SimError::Toml {
        origin: format!("builtin {} {name}", T::KIND),
        message: e.to_string(),
    })?;
    let mut merged = resolve_extends::<T>(base_table, origin, depth + 1)?;
    merge(&mut merged, table);
    Ok(merged)
}

/// Override `base` with `over`, recursing into tables present in both.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn builtin_text<T: DataFile>(name: &str) -> Result<&'static str, SimError> {
    T::NAMES
        .iter()
        .position(|n| *n == name)
        .map(|i| T::TEXTS[i])
        .ok_or_else(|| unknown::<T>(name))
}

fn unknown<T: DataFile>(name: &str) -> SimError {
    SimError::UnknownBuiltin {
        kind: T::KIND,
        name: name.to_string(),
        accepted: T::NAMES.join(", "),
    }
}
