//! `param list|get|set|save|load`: the parameter protocol from the shell.
//!
//! Parameter files are MAVProxy's `param save` format: one `NAME VALUE` per line, `#`
//! comments. QGroundControl's five-column `.params` lines (sysid compid name value type) are
//! read too. A file is checked whole (syntax, and every name against the vehicle's list)
//! before anything is sent.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, bail};
use serde_json::json;

use super::flight::emit;
use super::session::{LinkOpts, Session};
use crate::model::param_meta::MetaState;
use crate::model::params::ParamValue;
use crate::model::tx::Success;

/// Safety net on one parameter transaction (its retries end it sooner).
const TX_MAX: Duration = Duration::from_secs(60);

/// What `param` does.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ParamCmd {
    /// Print every parameter with unit and accepted range
    List,
    /// Print one parameter
    Get {
        /// Parameter name
        name: String,
    },
    /// Set one parameter; refused values are reported with the vehicle's reason
    Set {
        /// Parameter name
        name: String,
        /// New value
        value: String,
    },
    /// Write every parameter to FILE (NAME VALUE per line)
    Save {
        /// File to write
        file: std::path::PathBuf,
    },
    /// Set every parameter named in FILE
    Load {
        /// File to read
        file: std::path::PathBuf,
    },
}

fn parse_value(text: &str) -> anyhow::Result<f32> {
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => bail!("value {text:?} is not a finite number"),
    }
}

async fn list(s: &mut Session, sysid: u8) -> anyhow::Result<Vec<(String, ParamValue)>> {
    let now = s.now();
    let id = s.gcs.param_list(sysid, now);
    match s.finish(id, TX_MAX).await? {
        Success::Params(p) => {
            let mut v: Vec<(String, ParamValue)> = p.into_iter().collect();
            v.sort_by(|a, b| a.1.index.cmp(&b.1.index).then(a.0.cmp(&b.0)));
            Ok(v)
        }
        other => bail!("unexpected answer {other:?}"),
    }
}

async fn set(s: &mut Session, sysid: u8, name: &str, value: f32) -> anyhow::Result<f32> {
    let now = s.now();
    let id = s.gcs.param_set(sysid, name, value, now)?;
    match s.finish(id, TX_MAX).await? {
        Success::Param { value, .. } => Ok(value),
        other => bail!("unexpected answer {other:?}"),
    }
}

/// Parse a parameter file into (line, name, value); errors name the line and field.
pub fn parse_file(path: &Path, text: &str) -> anyhow::Result<Vec<(usize, String, f32)>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|c| !c.is_empty())
            .collect();
        let (name, value) = match cols.as_slice() {
            [name, value] => (*name, *value),
            [a, b, name, value, _type] if a.parse::<u8>().is_ok() && b.parse::<u8>().is_ok() => {
                (*name, *value)
            }
            _ => bail!(
                "{}:{n}: line: {line:?} is not `NAME VALUE` (or QGC's `SYSID COMPID NAME VALUE TYPE`)",
                path.display()
            ),
        };
        heli_protocol::param_id::encode_param_id(name)
            .map_err(|e| anyhow::anyhow!("{}:{n}: name: {e}", path.display()))?;
        let value = parse_value(value)
            .map_err(|e| anyhow::anyhow!("{}:{n}: value of {name}: {e}", path.display()))?;
        out.push((n, name.to_string(), value));
    }
    Ok(out)
}

/// The vehicle's parameter metadata, downloaded from it (component information over
/// MAVLink FTP). Without it the values are still shown, and stderr says why there is none.
async fn metadata(s: &mut Session, sysid: u8) -> MetaState {
    let now = s.now();
    let id = s.gcs.param_metadata(sysid, now);
    // A failure is recorded in the vehicle's metadata state, which says why below.
    let _ = s.finish(id, TX_MAX).await;
    let state = s
        .gcs
        .vehicle(sysid)
        .map(|v| v.metadata.clone())
        .unwrap_or_default();
    if let Some(note) = state.note() {
        eprintln!("vehicle {sysid}: {note}");
    }
    state
}

/// A parameter's metadata as JSON (`null` when the vehicle gave none).
fn meta_json(meta: &MetaState, name: &str) -> serde_json::Value {
    meta.get(name).map_or(serde_json::Value::Null, |m| {
        json!({
            "units": m.units,
            "min": m.min,
            "max": m.max,
            "default": m.default,
            "whole": m.whole(),
            "values": m.values.iter().map(|v| json!({"value": v.value, "description": v.description})).collect::<Vec<_>>(),
            "range": m.range_text(),
            "description": m.short_desc,
            "long_description": m.long_desc,
        })
    })
}

/// `param ...`.
pub async fn run(opts: &LinkOpts, cmd: &ParamCmd) -> anyhow::Result<()> {
    // A file to load is checked before anything is opened or sent.
    let to_load = match cmd {
        ParamCmd::Load { file } => {
            let text = std::fs::read_to_string(file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            Some(parse_file(file, &text)?)
        }
        ParamCmd::Set { value, .. } => {
            parse_value(value)?;
            None
        }
        _ => None,
    };
    let mut s = Session::open(opts).await?;
    let sysid = s.vehicle(opts.sysid, opts.wait()?).await?;
    match cmd {
        ParamCmd::List => {
            let meta = metadata(&mut s, sysid).await;
            let all = list(&mut s, sysid).await?;
            let human: Vec<String> = all
                .iter()
                .map(|(n, v)| {
                    let (unit, range) = meta.columns(n);
                    format!("{n:<16} {:>14} {unit:<8} {range}", v.value)
                })
                .collect();
            let map: serde_json::Map<String, serde_json::Value> = all
                .iter()
                .map(|(n, v)| (n.clone(), json!(v.value)))
                .collect();
            let metadata: serde_json::Map<String, serde_json::Value> = all
                .iter()
                .map(|(n, _)| (n.clone(), meta_json(&meta, n)))
                .collect();
            emit(
                opts,
                &human.join("\n"),
                json!({ "sysid": sysid, "params": map, "metadata": metadata,
                        "metadata_note": meta.note() }),
            );
        }
        ParamCmd::Get { name } => {
            let meta = metadata(&mut s, sysid).await;
            let now = s.now();
            let id = s.gcs.param_get(sysid, name, now)?;
            let Success::Param { value, .. } = s.finish(id, TX_MAX).await? else {
                bail!("unexpected answer");
            };
            let human = match meta.get(name) {
                Some(m) => format!(
                    "{name} = {value} {}  (accepted {}; default {})\n  {}",
                    m.units,
                    m.range_text(),
                    m.default.map_or_else(|| "?".to_string(), |d| d.to_string()),
                    m.short_desc
                ),
                None => format!("{name} = {value}"),
            };
            emit(
                opts,
                &human,
                json!({ "sysid": sysid, "name": name, "value": value,
                        "metadata": meta_json(&meta, name), "metadata_note": meta.note() }),
            );
        }
        ParamCmd::Set { name, value } => {
            let v = set(&mut s, sysid, name, parse_value(value)?).await?;
            emit(
                opts,
                &format!("vehicle {sysid}: {name} = {v}"),
                json!({ "sysid": sysid, "name": name, "value": v }),
            );
        }
        ParamCmd::Save { file } => {
            let all = list(&mut s, sysid).await?;
            let mut text = format!(
                "# heli-gcs parameters of vehicle {sysid}: {} values (NAME VALUE)\n",
                all.len()
            );
            for (n, v) in &all {
                text.push_str(&format!("{n:<16} {}\n", v.value));
            }
            std::fs::write(file, text)
                .with_context(|| format!("cannot write {}", file.display()))?;
            emit(
                opts,
                &format!(
                    "vehicle {sysid}: {} parameters saved to {}",
                    all.len(),
                    file.display()
                ),
                json!({ "sysid": sysid, "saved": all.len(), "file": file }),
            );
        }
        ParamCmd::Load { file } => {
            let entries = to_load.unwrap_or_default();
            let known = list(&mut s, sysid).await?;
            for (n, name, _) in &entries {
                if !known.iter().any(|(k, _)| k == name) {
                    bail!(
                        "{}:{n}: name: {name} is not a parameter of vehicle {sysid}; nothing was set",
                        file.display()
                    );
                }
            }
            let mut failures = Vec::new();
            let mut changed = 0;
            for (_, name, value) in &entries {
                let current = known.iter().find(|(k, _)| k == name).map(|(_, v)| v.value);
                if current == Some(*value) {
                    continue;
                }
                match set(&mut s, sysid, name, *value).await {
                    Ok(_) => changed += 1,
                    Err(e) => failures.push(e.to_string()),
                }
            }
            if !failures.is_empty() {
                bail!(
                    "{} of {} parameter(s) not set:\n  {}",
                    failures.len(),
                    entries.len(),
                    failures.join("\n  ")
                );
            }
            emit(
                opts,
                &format!(
                    "vehicle {sysid}: {} parameters loaded from {} ({changed} changed)",
                    entries.len(),
                    file.display()
                ),
                json!({ "sysid": sysid, "loaded": entries.len(), "changed": changed }),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_files_parse_both_layouts_and_errors_name_the_line() {
        let p = Path::new("p.parm");
        let ok = parse_file(p, "# c\nREF_WN 4.5\n\n1 1 FS_GCS_ACTION 4 9\nA,2\n").expect("ok");
        assert_eq!(
            ok,
            vec![
                (2, "REF_WN".to_string(), 4.5),
                (4, "FS_GCS_ACTION".to_string(), 4.0),
                (5, "A".to_string(), 2.0)
            ]
        );
        let e = parse_file(p, "REF_WN 1\nREF_WN nan\n").expect_err("nan");
        assert!(
            e.to_string().starts_with("p.parm:2: value of REF_WN"),
            "{e}"
        );
        let e = parse_file(p, "ONLY_A_NAME\n").expect_err("one column");
        assert!(e.to_string().starts_with("p.parm:1: line"), "{e}");
        let e = parse_file(p, "SEVENTEEN_CHARS_X 1\n").expect_err("long");
        assert!(e.to_string().starts_with("p.parm:1: name"), "{e}");
    }
}
