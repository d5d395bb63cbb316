//! Start-up and shutdown pieces of `run`: the parameter file, the signing key and the
//! signals. Problems that must not stop the vehicle (a corrupt parameter file) come back as
//! notes for stderr and STATUSTEXT; problems that must (an unreadable key) are errors.

use crate::control::registry::ControllerKind;
use crate::params::ParamStore;
use crate::params::file::{self, ParamFileError};
use anyhow::Context as _;
use heli_protocol::SigningKey;
use heli_sim::Profile;
use std::future::Future;
use std::path::{Path, PathBuf};

/// The parameters to start with, where to save them, and what to tell the operator.
#[derive(Debug)]
pub struct StartParams {
    /// Values in force.
    pub store: ParamStore,
    /// Where accepted changes are written (`None`: nowhere; a corrupt file is never
    /// overwritten).
    pub persist: Option<PathBuf>,
    /// Problems found, for stderr and STATUSTEXT.
    pub notes: Vec<String>,
}

pub use crate::eval::run::profile_gains;

/// Defaults for `profile`, then the `--params` file, then the `--controller` given on the
/// command line.
pub fn load_params(
    profile: &Profile,
    path: Option<&Path>,
    controller: Option<ControllerKind>,
) -> StartParams {
    let mut store = ParamStore::new(profile_gains(profile));
    let mut notes = Vec::new();
    let mut persist = path.map(Path::to_path_buf);
    if let Some(p) = path {
        match file::load_report(p) {
            Ok(None) => {}
            Ok(Some(loaded)) => {
                let problems = loaded.problems.into_iter();
                for problem in problems.chain(store.apply_map(&loaded.values)) {
                    notes.push(format!("params file: {problem}"));
                }
            }
            Err(e @ ParamFileError::Corrupt { .. }) | Err(e @ ParamFileError::Io { .. }) => {
                notes.push(format!(
                    "{e}; using defaults and leaving the file untouched"
                ));
                persist = None;
            }
        }
    }
    if let Some(c) = controller {
        store = store.with_controller(c);
    }
    StartParams {
        store,
        persist,
        notes,
    }
}

/// The signing key in `path` (64 hex characters), if one was given.
pub fn signing_key(path: Option<&Path>) -> anyhow::Result<Option<SigningKey>> {
    path.map(|p| {
        SigningKey::from_file(p)
            .with_context(|| "--signing-key: expected a file with 64 hex characters")
    })
    .transpose()
}

/// Resolves on the first SIGINT or SIGTERM.
pub fn shutdown_signal() -> anyhow::Result<impl Future<Output = ()>> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut int = signal(SignalKind::interrupt()).context("cannot watch SIGINT")?;
    let mut term = signal(SignalKind::terminate()).context("cannot watch SIGTERM")?;
    Ok(async move {
        tokio::select! {
            _ = int.recv() => {}
            _ = term.recv() => {}
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Profile {
        Profile::builtin("paper").unwrap()
    }

    #[test]
    fn profile_limits_are_applied() {
        // The rig's rotors (±2.85 N) cap the gains' ±20 at what both give together.
        let rig = Profile::builtin("rig").unwrap();
        let g = profile_gains(&rig);
        assert!((g.autopilot.signal_limit - 5.7).abs() < 1e-12);
        assert_eq!(g.autopilot.rotor_max, rig.rotors.thrust_max);
        let s = load_params(&rig, None, None);
        let i = s.store.index_of("AP_SIG_LIM").unwrap();
        assert_eq!(s.store.value(i), Some(g.autopilot.signal_limit));
        // The paper's unlimited rotors leave the paper's ±20 of the gains.
        let g = profile_gains(&paper());
        assert_eq!(g.autopilot.signal_limit, 20.0);
        assert_eq!(g.autopilot.rotor_max, f64::INFINITY);
    }

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("heli-setup-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d.join("params.toml")
    }

    #[test]
    fn a_missing_file_gives_defaults_and_will_be_created() {
        let p = tmp("missing");
        let s = load_params(&paper(), Some(&p), None);
        assert!(s.notes.is_empty());
        assert_eq!(s.persist.as_deref(), Some(p.as_path()));
        assert_eq!(s.store.controller(), ControllerKind::It2);
    }

    #[test]
    fn a_corrupt_file_is_reported_kept_and_never_written() {
        let p = tmp("corrupt");
        std::fs::write(&p, "garbage [[[").unwrap();
        let s = load_params(&paper(), Some(&p), Some(ControllerKind::Pid));
        assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
        assert!(s.notes[0].contains("corrupt"));
        assert!(s.persist.is_none());
        assert_eq!(s.store.controller(), ControllerKind::Pid);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "garbage [[[");
    }

    #[test]
    fn saved_values_come_back_and_bad_ones_are_noted() {
        let p = tmp("values");
        let mut st = ParamStore::new(profile_gains(&paper()));
        st.set_by_name("REF_WN", 3.0).unwrap();
        let mut map = st.to_map();
        map.insert("SR_ATTITUDE".into(), 1e6);
        file::save(&p, &map).unwrap();
        let s = load_params(&paper(), Some(&p), None);
        assert_eq!(s.store.gains().reference.omega_n, 3.0);
        assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
    }
}
