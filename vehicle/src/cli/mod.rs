//! The measuring subcommands of `heli-vehicle` (`evaluate`, `tune`, `montecarlo`) and the
//! `controllers` list: thin drivers that parse arguments, call `heli_vehicle::eval` and
//! print. Human output goes to stdout, except with `--json`, where stdout carries exactly one
//! JSON document; progress bars go to stderr and only when it is a terminal.

pub mod controllers;
pub mod evaluate;
pub mod montecarlo;
pub mod tune;

use anyhow::Context as _;
use heli_vehicle::control::registry::Gains;
use heli_vehicle::eval::matrix::gains_for;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal as _;
use std::path::Path;

/// A progress bar on stderr when it is a terminal, else a hidden one (no output at all).
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style =
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(what.to_string());
    pb
}

/// The gains of a `--gains FILE` option, read once.
pub fn gains_file(path: Option<&Path>) -> anyhow::Result<Option<Gains>> {
    path.map(|p| {
        Gains::load(p).with_context(
            || "--gains: expected a gains TOML file (as written by `heli-vehicle tune`)",
        )
    })
    .transpose()
}

/// The gains to fly under `profile`: the `--gains` file when given, else the profile's
/// checked-in tuned gains (defaults for a profile without any).
pub fn gains_under(file: &Option<Gains>, profile: &str) -> Gains {
    file.clone().unwrap_or_else(|| gains_for(profile))
}

/// A file-name-safe form of a name (scenario and profile names come from user files).
pub fn file_part(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_parts_are_safe() {
        assert_eq!(file_part("mass-double"), "mass-double");
        assert_eq!(file_part("../x y/ζ"), ".._x_y__");
    }
}
