//! `heli-vehicle params`: the parameter table as text, or as `docs/parameters.md`
//! (`--markdown`); a test keeps the committed file in step with the table.

use super::store::ParamStore;
use super::table::{Kind, PARAMS};

/// Arguments of `heli-vehicle params`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Print the Markdown reference (docs/parameters.md) instead of a plain list
    #[arg(long)]
    pub markdown: bool,
    /// Show the defaults of this profile's tuned gains
    #[arg(long, default_value = "paper", value_name = "P")]
    pub profile: String,
}

/// The defaults a vehicle flying `profile` (a built-in name or a profile file) starts with:
/// the same gains and profile-derived limits `run` applies, so what this prints is what flies.
pub fn defaults(profile: &str) -> anyhow::Result<ParamStore> {
    let profile = heli_sim::Profile::resolve(profile)?;
    Ok(ParamStore::new(crate::eval::run::profile_gains(&profile)))
}

/// `heli-vehicle params`.
pub fn print(args: &Args) -> anyhow::Result<()> {
    let store = defaults(&args.profile)?;
    if args.markdown {
        print!("{}", markdown(&store));
    } else {
        for (i, p) in PARAMS.iter().enumerate() {
            let v = store.value(i).unwrap_or(f64::NAN) as f32;
            println!(
                "{:<16} {:>12} {:<8} [{} .. {}]  {}",
                p.name, v, p.unit, p.min, p.max, p.description
            );
        }
    }
    Ok(())
}

/// The whole parameter reference as Markdown, with the defaults in force in `store`.
pub fn markdown(store: &ParamStore) -> String {
    let mut s = String::from(
        "# Vehicle parameters\n\n\
         Generated from the parameter table in `vehicle/src/params/table.rs` by\n\
         `heli-vehicle params --markdown > docs/parameters.md` (a test checks it is current).\n\
         Every gain, the controllers' and the shared `REF_`, `AP_` and `EST_` ones, comes from\n\
         its spec row (`vehicle/src/control/spec.rs`, the rows next to each struct); a row also\n\
         gives the rule the law checks (> 0, >= 0, [0, 1)) and, for a controller's gain, the\n\
         narrower range the tuner searches (docs/control.md §8; the shared ones are not tuned).\n\n\
         Every parameter travels as MAV_PARAM_TYPE_REAL32 in PARAM_VALUE / PARAM_SET, in the\n\
         order below (the index, which holds for one run: across versions a parameter is its\n\
         name, see docs/protocol.md, Parameters). A set that is not finite, is outside the\n\
         range, is not a whole number where one is needed, or that the rules or the controllers\n\
         refuse is answered with PARAM_VALUE carrying the unchanged value and a STATUSTEXT\n\
         saying why. Accepted values are saved to the `--params` file at once and on\n\
         shutdown. The defaults of the gains (\"tuned\") are the checked-in tuned gains of the\n\
         profile flown (`vehicle/gains/paper.toml`, `vehicle/gains/rig.toml`); `heli-vehicle\n\
         params [--profile P]` prints them.\n\n\
         | # | Name | Unit | Range | Default | Description |\n\
         |---|------|------|-------|---------|-------------|\n",
    );
    for (i, p) in PARAMS.iter().enumerate() {
        // Gain defaults are the tuned gains, which retuning changes: the reference points to
        // the gains files instead of copying numbers that would go stale.
        let default = match p.default {
            Some(_) => format!("{}", store.value(i).unwrap_or(f64::NAN) as f32),
            None => "tuned".to_string(),
        };
        let range = match p.kind {
            Kind::Choice(c) => c
                .iter()
                .map(|(v, n)| format!("{v} {n}"))
                .collect::<Vec<_>>()
                .join(", "),
            Kind::Integer => format!("{} … {} (whole)", p.min, p.max),
            Kind::Real => format!("{} … {}", p.min, p.max),
        };
        s.push_str(&format!(
            "| {i} | `{}` | {} | {range} | {} | {} |\n",
            p.name,
            p.unit,
            default,
            p.description.replace('|', "\\|")
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_shows_the_limits_the_vehicle_flies_with() {
        // `heli-vehicle params --profile rig` once printed AP_SIG_LIM = 20 (the gains file)
        // while `run` flew with 5.7 (derived from the rig's rotors).
        for name in heli_sim::Profile::builtin_names() {
            let profile = heli_sim::Profile::builtin(name).expect("built-in profile");
            let flown = crate::run::setup::load_params(&profile, None, None).store;
            let shown = defaults(name).expect("built-in profile");
            assert_eq!(shown.to_map(), flown.to_map(), "{name}");
        }
        assert!(defaults("no-such-profile").is_err());
    }

    #[test]
    fn committed_parameter_docs_are_current() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/parameters.md");
        let expected = markdown(&defaults("paper").expect("built-in profile"));
        let committed = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            committed == expected,
            "docs/parameters.md is out of date: run `cargo run -p heli-vehicle -- params --markdown > docs/parameters.md`"
        );
    }
}
