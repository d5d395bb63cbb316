//! The `--params FILE`: parameter values by name in TOML, written atomically (a temporary
//! file in the same directory, synced, then renamed over the old one) so a crash never
//! leaves half a file.
//!
//! Loading is per entry: an entry whose value is not a number (`A = "x"`) is reported and
//! skipped, and the file's other entries still count (issue 10 item 9: one string value made
//! the whole file "corrupt", its valid entries ignored and nothing saved for the run). Only a
//! file that is not a `[params]` table at all is corrupt. Temporary files left by a writer
//! that was killed (`.NAME.tmpPID` whose process is gone) are removed when the file is
//! loaded.
//!
//! ```toml
//! [params]
//! CTRL_TYPE = 0.0
//! IT2_E_K = 25.0
//! ```

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a parameter file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    /// Reading or writing failed.
    #[error("parameter file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a valid parameter file; it is left as it is.
    #[error(
        "parameter file {path} is corrupt ({message}); expected a [params] table of NAME = number"
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
}

#[derive(serde::Serialize)]
struct FileBody {
    params: BTreeMap<String, f64>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBody {
    params: BTreeMap<String, toml::Value>,
}

/// What a parameter file held: its numeric entries, and the entries that could not be used.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Loaded {
    /// NAME → value of every numeric entry.
    pub values: BTreeMap<String, f64>,
    /// One line per entry skipped (and per stale temporary file removed).
    pub problems: Vec<String>,
}

/// Read the values in `path`; `Ok(None)` when the file does not exist yet. Entries that are
/// not numbers are left out (see [`load_report`] for what was left out).
pub fn load(path: &Path) -> Result<Option<BTreeMap<String, f64>>, ParamFileError> {
    Ok(load_report(path)?.map(|l| l.values))
}

/// Read `path` entry by entry, removing stale temporary files beside it first.
pub fn load_report(path: &Path) -> Result<Option<Loaded>, ParamFileError> {
    let removed = remove_stale_temporaries(path);
    let text = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(ParamFileError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
    };
    let corrupt = |message: String| ParamFileError::Corrupt {
        path: path.to_path_buf(),
        message,
    };
    let text = String::from_utf8(text).map_err(|e| corrupt(e.to_string()))?;
    let body: RawBody = toml::from_str(&text).map_err(|e| corrupt(e.message().to_string()))?;
    let mut loaded = Loaded {
        problems: removed,
        ..Loaded::default()
    };
    for (name, v) in body.params {
        match v {
            toml::Value::Float(f) => {
                loaded.values.insert(name, f);
            }
            toml::Value::Integer(i) => {
                loaded.values.insert(name, i as f64);
            }
            other => loaded.problems.push(format!(
                "{name} = {other} is not a number: ignored, default kept"
            )),
        }
    }
    Ok(Some(loaded))
}

/// Remove `.NAME.tmpPID` files beside `path` whose writer process no longer runs (killed
/// mid-save); returns a line for each removed.
fn remove_stale_temporaries(path: &Path) -> Vec<String> {
    let (Some(dir), Some(name)) = (parent_dir(path), path.file_name()) else {
        return Vec::new();
    };
    let prefix = format!(".{}.tmp", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file.strip_prefix(&prefix) else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        // Linux: a live process has /proc/PID. Our own pid is never stale while we run.
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive && std::fs::remove_file(e.path()).is_ok() {
            removed.push(format!("removed stale temporary file {file}"));
        }
    }
    removed
}

fn parent_dir(path: &Path) -> Option<PathBuf> {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => Some(d.to_path_buf()),
        _ => Some(PathBuf::from(".")),
    }
}

/// The file's text for these values.
pub fn render(values: &BTreeMap<String, f64>) -> String {
    let body = FileBody {
        params: values.clone(),
    };
    let table = toml::to_string(&body).unwrap_or_default();
    format!(
        "# heli-vehicle parameters, written by the vehicle (docs/parameters.md lists them).\n{table}"
    )
}

/// Write `values` to `path` atomically.
pub fn save(path: &Path, values: &BTreeMap<String, f64>) -> Result<(), ParamFileError> {
    let io = |source| ParamFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = parent_dir(path).unwrap_or_else(|| PathBuf::from("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(render(values).as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("heli-params-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn save_then_load_round_trips() {
        let d = tmpdir("rt");
        let p = d.join("p.toml");
        assert!(load(&p).unwrap().is_none());
        let mut v = BTreeMap::new();
        v.insert("IT2_E_K".to_string(), 30.5);
        v.insert("CTRL_TYPE".to_string(), 1.0);
        save(&p, &v).unwrap();
        assert_eq!(load(&p).unwrap().unwrap(), v);
        let leftovers: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "no temporary file left behind");
    }

    #[test]
    fn corrupt_files_are_reported_and_left_alone() {
        let d = tmpdir("bad");
        let p = d.join("p.toml");
        for text in ["not toml [[[", "[other]\n", "\u{0}\u{1}"] {
            std::fs::write(&p, text).unwrap();
            let e = load(&p).expect_err(text);
            assert!(e.to_string().contains("corrupt"), "{e}");
            assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
        }
    }

    #[test]
    fn one_string_value_does_not_make_the_file_corrupt() {
        let d = tmpdir("string");
        let p = d.join("p.toml");
        std::fs::write(
            &p,
            "[params]\nA = \"x\"\nIT2_E_K = 30.5\nCTRL_TYPE = 2\nB = true\n",
        )
        .unwrap();
        let l = load_report(&p).unwrap().unwrap();
        assert_eq!(l.values.get("IT2_E_K"), Some(&30.5));
        assert_eq!(
            l.values.get("CTRL_TYPE"),
            Some(&2.0),
            "integers are numbers too"
        );
        assert_eq!(l.values.len(), 2);
        assert_eq!(l.problems.len(), 2, "{:?}", l.problems);
        assert!(l.problems.iter().any(|p| p.starts_with("A = ")));
    }

    #[test]
    fn stale_temporaries_are_cleaned() {
        let d = tmpdir("stale");
        let p = d.join("p.toml");
        // pid 0x7fffffff: no such process. Our own pid and other files are kept.
        let stale = d.join(".p.toml.tmp2147483647");
        let mine = d.join(format!(".p.toml.tmp{}", std::process::id()));
        let other = d.join(".q.toml.tmp2147483647");
        for f in [&stale, &mine, &other] {
            std::fs::write(f, "x").unwrap();
        }
        let l = load_report(&p).unwrap();
        assert!(l.is_none(), "the file itself does not exist");
        assert!(!stale.exists());
        assert!(mine.exists() && other.exists());
        std::fs::write(&p, "[params]\n").unwrap();
        std::fs::write(&stale, "x").unwrap();
        let l = load_report(&p).unwrap().unwrap();
        assert!(l.problems[0].contains("stale"), "{:?}", l.problems);
    }
}
