//! `heli-vehicle controllers`: the controllers the vehicle can fly, from
//! [`ControllerKind::ALL`] (CTRL_TYPE order), one name a line, so that scripts read the list
//! from the binary instead of repeating it; `--json` adds each one's CTRL_TYPE index and the
//! tuner's free gains (name, value, search range, scale) under a profile's tuned gains
//! or a gains file.

use super::{gains_file, gains_under};
use crate::control::FreeGain;
use crate::control::registry::{ControllerKind, tunable};
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `heli-vehicle controllers`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Print one JSON document: per controller its index, name and free gains
    #[arg(long)]
    pub json: bool,
    /// The profile whose checked-in tuned gains give the free gains' values (with --json)
    #[arg(long, default_value = "paper", value_name = "P")]
    pub profile: String,
    /// A gains file to take the values (and the it2 structure options) from instead
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
}

#[derive(Serialize)]
struct Entry {
    index: usize,
    name: &'static str,
    free_gains: Vec<FreeGain>,
}

/// Run `controllers`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if !args.json {
        for kind in ControllerKind::ALL {
            println!("{kind}");
        }
        return Ok(());
    }
    let mut gains = gains_under(&gains_file(args.gains.as_deref())?, &args.profile);
    let controllers: Vec<Entry> = ControllerKind::ALL
        .into_iter()
        .map(|kind| Entry {
            index: kind.index(),
            name: kind.name(),
            free_gains: tunable(kind, &mut gains).free_gains(),
        })
        .collect();
    let doc = serde_json::json!({ "profile": args.profile, "controllers": controllers });
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(())
}
