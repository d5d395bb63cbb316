//! Which controller: the six kinds the vehicle can fly, named as the CLIs, the gains files'
//! tables, the evaluation tables and their JSON name them.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One of the controllers. [`ControllerKind::ALL`] is the order tables list them and the
/// CTRL_TYPE parameter's index.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
#[value(rename_all = "lower")]
pub enum ControllerKind {
    /// The paper's adaptive IT2 fuzzy controller.
    It2,
    /// Its type-1 ablation.
    T1,
    /// PID: the PD backbone plus integral action.
    Pid,
    /// Adaptive computed torque (the paper's reference 34).
    Adaptive,
    /// Adaptive sliding mode (the paper's reference 37).
    Asmc,
    /// Vendor-style LQR with integral states.
    Lqr,
}

impl ControllerKind {
    /// Every kind, in table order (CTRL_TYPE's index order).
    pub const ALL: [Self; 6] = [
        Self::It2,
        Self::T1,
        Self::Pid,
        Self::Adaptive,
        Self::Asmc,
        Self::Lqr,
    ];

    /// The name the CLIs, files, tables and JSON use.
    pub const fn name(self) -> &'static str {
        match self {
            Self::It2 => "it2",
            Self::T1 => "t1",
            Self::Pid => "pid",
            Self::Adaptive => "adaptive",
            Self::Asmc => "asmc",
            Self::Lqr => "lqr",
        }
    }

    /// Its index in [`Self::ALL`] (the CTRL_TYPE value): the declaration order.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The known names, comma-separated (for messages).
    pub fn known() -> String {
        Self::ALL.map(Self::name).join(", ")
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

/// A name that is not a controller's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller {0:?}; known: {known}", known = ControllerKind::known())]
pub struct UnknownController(pub String);

impl FromStr for ControllerKind {
    type Err = UnknownController;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownController(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn names_parse_back_and_serialise_as_themselves() {
        for k in ControllerKind::ALL {
            assert_eq!(k.name().parse::<ControllerKind>(), Ok(k));
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
            let v = k.to_possible_value().unwrap();
            assert_eq!(v.get_name(), k.name());
            assert_eq!(ControllerKind::ALL[k.index()], k);
        }
    }

    #[test]
    fn an_unknown_name_is_refused_with_the_known_ones() {
        let e = "nope".parse::<ControllerKind>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown controller \"nope\"; known: it2, t1, pid, adaptive, asmc, lqr"
        );
    }
}
