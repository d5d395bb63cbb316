//! Diagnostics shared by `heli-vehicle`, `heli-gcs` and `heli-sim`: one tracing subscriber
//! writing to stderr, chosen by `--log-level` or `RUST_LOG`.
//!
//! Precedence (documented in each binary's `--help`): an explicit `--log-level` wins; else a
//! valid `RUST_LOG` (full `EnvFilter` syntax, e.g. `heli_vehicle::link=debug`); else the
//! binary's default. An invalid `RUST_LOG` is reported once on stderr and ignored, so a typo
//! cannot silence the diagnostics of a flight. stdout stays free for the programs' output
//! (CSV, JSON lines, the terminal view). [`exit_code`] is the binaries' one way to end:
//! the error on stderr, the exit status from the outcome. [`cpu::guard`] runs first in each
//! of the three: a binary compiled for instructions this CPU lacks refuses to start rather than
//! die of SIGILL.

pub mod cpu;

use std::io::IsTerminal;
use std::process::ExitCode;

use tracing_subscriber::EnvFilter;

/// How much to say on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogLevel {
    /// Nothing.
    Off,
    /// Failures only.
    Error,
    /// Failures and conditions the operator should know about.
    Warn,
    /// Also start-up and shutdown milestones.
    Info,
    /// Also per-event detail (socket errors, dropped frames).
    Debug,
    /// Everything.
    Trace,
}

impl LogLevel {
    /// The `EnvFilter` directive for this level.
    pub fn directive(self) -> &'static str {
        match self {
            LogLevel::Off => "off",
            LogLevel::Error => "error",
            LogLevel::Warn => "warn",
            LogLevel::Info => "info",
            LogLevel::Debug => "debug",
            LogLevel::Trace => "trace",
        }
    }
}

/// The `--log-level` option, for `#[command(flatten)]` into a binary's arguments.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct LogArgs {
    /// Diagnostics on stderr from this level up [default: $RUST_LOG if set, else the
    /// program's default]
    #[arg(long, value_enum, value_name = "LEVEL", global = true)]
    pub log_level: Option<LogLevel>,
}

/// Which filter to install, and a complaint to print if `RUST_LOG` was unusable.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Choice {
    /// `EnvFilter` directives.
    pub directives: String,
    /// Why `RUST_LOG` was ignored, if it was.
    pub warning: Option<String>,
}

/// Pick the filter from `--log-level`, the value of `RUST_LOG` and the program's default
/// (pure, so the precedence is unit-tested).
pub fn choose(level: Option<LogLevel>, rust_log: Option<&str>, default: LogLevel) -> Choice {
    if let Some(l) = level {
        return Choice {
            directives: l.directive().to_string(),
            warning: None,
        };
    }
    let fallback = |warning| Choice {
        directives: default.directive().to_string(),
        warning,
    };
    match rust_log.map(str::trim) {
        None | Some("") => fallback(None),
        Some(s) => match EnvFilter::try_new(s) {
            Ok(_) => Choice {
                directives: s.to_string(),
                warning: None,
            },
            Err(e) => fallback(Some(format!(
                "RUST_LOG={s:?} ignored ({e}); logging at {}",
                default.directive()
            ))),
        },
    }
}

/// Install the stderr subscriber for `args` (once per process; later calls do nothing).
pub fn init(args: &LogArgs, default: LogLevel) {
    let rust_log = std::env::var("RUST_LOG").ok();
    let choice = choose(args.log_level, rust_log.as_deref(), default);
    if let Some(w) = &choice.warning {
        // The subscriber is not up yet: this one line goes straight to stderr.
        eprintln!("warning: {w}");
    }
    let filter = EnvFilter::try_new(&choice.directives)
        .unwrap_or_else(|_| EnvFilter::new(default.directive()));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour only for a person at a terminal: logs captured to files stay plain text.
        .with_ansi(std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none())
        .try_init();
}

/// A binary's outcome as its exit code: 0 on success; 1 on failure, after one stderr line
/// `PROGRAM: error: …` with the error and its causes (clap exits with 2 on bad usage).
pub fn exit_code<E: std::fmt::Display>(program: &str, result: Result<(), E>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_level_flag_wins_over_rust_log() {
        let c = choose(Some(LogLevel::Debug), Some("error"), LogLevel::Warn);
        assert_eq!(c.directives, "debug");
        assert_eq!(c.warning, None);
    }

    #[test]
    fn rust_log_is_honoured_with_its_full_syntax() {
        let c = choose(None, Some("warn,heli_vehicle::link=debug"), LogLevel::Info);
        assert_eq!(c.directives, "warn,heli_vehicle::link=debug");
        assert_eq!(c.warning, None);
    }

    #[test]
    fn no_or_empty_rust_log_gives_the_default() {
        assert_eq!(choose(None, None, LogLevel::Info).directives, "info");
        assert_eq!(choose(None, Some("  "), LogLevel::Warn).directives, "warn");
    }

    #[test]
    fn invalid_rust_log_is_reported_not_silencing() {
        let c = choose(None, Some("heli=notalevel"), LogLevel::Info);
        assert_eq!(c.directives, "info");
        let w = c.warning.expect("a warning");
        assert!(w.contains("RUST_LOG") && w.contains("notalevel"), "{w}");
    }

    #[test]
    fn every_level_is_a_valid_filter() {
        for l in [
            LogLevel::Off,
            LogLevel::Error,
            LogLevel::Warn,
            LogLevel::Info,
            LogLevel::Debug,
            LogLevel::Trace,
        ] {
            assert!(EnvFilter::try_new(l.directive()).is_ok(), "{l:?}");
        }
    }
}
