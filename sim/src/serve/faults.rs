//! Faults `heli-sim serve` injects at run time: its own parameters, set over its link with
//! PARAM_SET (answered with PARAM_VALUE) or scheduled on the command line with
//! `--fault T:NAME=VALUE` (applied at plant time T, so a run stays replayable).
//!
//! | name | meaning | range |
//! |---|---|---|
//! | `SIM_NOISE` | extra Gaussian noise on every angle, rad (std), added in whole counts | 0…0.5 |
//! | `SIM_FREEZE` | axes whose encoder reading freezes (bits: 1 ε, 2 θ, 4 ψ) | 0…7 |
//! | `SIM_DROP` | axes whose encoder gives no reading (NaN on the wire) | 0…7 |
//! | `SIM_STALE` | 1: the whole sample freezes, timestamp included (a DAQ that stopped latching) | 0, 1 |
//! | `SIM_THR_F`, `SIM_THR_B` | thrust factor of the front / back rotor (0 = lost) | 0…1 |
//! | `SIM_LAT_MS` | added delay before each reply, ms of wall time | 0…5000 |
//! | `SIM_LOSS` | probability that a reply is dropped | 0…1 |
//! | `SIM_MUTE` | 1: answer nothing (a dead link without killing the process) | 0, 1 |

use std::fmt;

/// One parameter: name, range, whether it must be a whole number.
struct Spec {
    name: &'static str,
    min: f64,
    max: f64,
    whole: bool,
}

const SPECS: [Spec; 9] = [
    Spec {
        name: "SIM_NOISE",
        min: 0.0,
        max: 0.5,
        whole: false,
    },
    Spec {
        name: "SIM_FREEZE",
        min: 0.0,
        max: 7.0,
        whole: true,
    },
    Spec {
        name: "SIM_DROP",
        min: 0.0,
        max: 7.0,
        whole: true,
    },
    Spec {
        name: "SIM_STALE",
        min: 0.0,
        max: 1.0,
        whole: true,
    },
    Spec {
        name: "SIM_THR_F",
        min: 0.0,
        max: 1.0,
        whole: false,
    },
    Spec {
        name: "SIM_THR_B",
        min: 0.0,
        max: 1.0,
        whole: false,
    },
    Spec {
        name: "SIM_LAT_MS",
        min: 0.0,
        max: 5000.0,
        whole: false,
    },
    Spec {
        name: "SIM_LOSS",
        min: 0.0,
        max: 1.0,
        whole: false,
    },
    Spec {
        name: "SIM_MUTE",
        min: 0.0,
        max: 1.0,
        whole: true,
    },
];

/// The fault parameters in force (all zero / nominal by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults {
    values: [f64; 9],
}

impl Default for Faults {
    fn default() -> Self {
        let mut values = [0.0; 9];
        values[4] = 1.0;
        values[5] = 1.0;
        Self { values }
    }
}

/// Why a fault parameter was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultError {
    /// Not one of ours.
    #[error("unknown simulator parameter {0:?}; known: {known}", known = names().join(", "))]
    Unknown(String),
    /// Outside its range or not whole.
    #[error("{name} = {value} refused: expected {what} from {min} to {max}")]
    Range {
        /// Parameter.
        name: &'static str,
        /// Value given.
        value: f64,
        /// "a number" or "a whole number".
        what: &'static str,
        /// Range.
        min: f64,
        /// Range.
        max: f64,
    },
    /// `--fault` not of the form T:NAME=VALUE.
    #[error("--fault {0:?}: expected T:NAME=VALUE (plant time in s, e.g. 2.5:SIM_DROP=4)")]
    Syntax(String),
}

/// Every parameter name, in index order.
pub fn names() -> Vec<&'static str> {
    SPECS.iter().map(|s| s.name).collect()
}

impl Faults {
    /// Index of `name`.
    pub fn index_of(name: &str) -> Option<usize> {
        SPECS.iter().position(|s| s.name == name)
    }

    /// Number of parameters.
    pub fn count() -> usize {
        SPECS.len()
    }

    /// Name and value at `index`.
    pub fn get(&self, index: usize) -> Option<(&'static str, f64)> {
        Some((SPECS.get(index)?.name, self.values[index]))
    }

    /// Set `name` to `value` after checking it.
    pub fn set(&mut self, name: &str, value: f64) -> Result<usize, FaultError> {
        let i = Self::index_of(name).ok_or_else(|| FaultError::Unknown(name.to_owned()))?;
        let s = &SPECS[i];
        let ok = value.is_finite()
            && value >= s.min
            && value <= s.max
            && (!s.whole || value.fract() == 0.0);
        if !ok {
            return Err(FaultError::Range {
                name: s.name,
                value,
                what: if s.whole {
                    "a whole number"
                } else {
                    "a number"
                },
                min: s.min,
                max: s.max,
            });
        }
        self.values[i] = value;
        Ok(i)
    }

    /// Extra angle noise std, rad.
    pub fn noise(&self) -> f64 {
        self.values[0]
    }
    /// Whether `axis`'s reading is frozen.
    pub fn frozen(&self, axis: usize) -> bool {
        (self.values[1] as u32) & (1 << axis) != 0
    }
    /// Whether `axis` gives no reading.
    pub fn dropped(&self, axis: usize) -> bool {
        (self.values[2] as u32) & (1 << axis) != 0
    }
    /// Whether the whole sample is frozen.
    pub fn stale(&self) -> bool {
        self.values[3] != 0.0
    }
    /// Thrust factors (front, back).
    pub fn thrust(&self) -> (f64, f64) {
        (self.values[4], self.values[5])
    }
    /// Added reply delay, s.
    pub fn latency_s(&self) -> f64 {
        self.values[6] / 1000.0
    }
    /// Reply loss probability.
    pub fn loss(&self) -> f64 {
        self.values[7]
    }
    /// Whether the link is muted.
    pub fn muted(&self) -> bool {
        self.values[8] != 0.0
    }
}

/// A fault parameter change due at a plant time.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledFault {
    /// Plant time, s.
    pub t: f64,
    /// Parameter.
    pub name: String,
    /// Value.
    pub value: f64,
}

impl std::str::FromStr for ScheduledFault {
    type Err = FaultError;

    fn from_str(s: &str) -> Result<Self, FaultError> {
        let bad = || FaultError::Syntax(s.to_owned());
        let (t, rest) = s.split_once(':').ok_or_else(bad)?;
        let (name, value) = rest.split_once('=').ok_or_else(bad)?;
        let t: f64 = t.trim().parse().map_err(|_| bad())?;
        let value: f64 = value.trim().parse().map_err(|_| bad())?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(bad());
        }
        let name = name.trim().to_owned();
        // Check name and value now, so a typo fails at start and not mid-run.
        Faults::default().set(&name, value)?;
        Ok(Self { t, name, value })
    }
}

impl fmt::Display for ScheduledFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}={}", self.t, self.name, self.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_are_checked_and_scheduled_ones_parse() {
        let mut f = Faults::default();
        assert_eq!(f.thrust(), (1.0, 1.0));
        f.set("SIM_DROP", 4.0).unwrap();
        assert!(f.dropped(2) && !f.dropped(0));
        assert!(matches!(
            f.set("SIM_DROP", 1.5),
            Err(FaultError::Range { .. })
        ));
        assert!(matches!(
            f.set("SIM_LOSS", f64::NAN),
            Err(FaultError::Range { .. })
        ));
        let e = f.set("SIM_NOPE", 1.0).unwrap_err().to_string();
        assert!(e.contains("SIM_MUTE"), "{e}");
        let s: ScheduledFault = "2.5:SIM_THR_F=0".parse().unwrap();
        assert_eq!((s.t, s.name.as_str(), s.value), (2.5, "SIM_THR_F", 0.0));
        for bad in [
            "SIM_THR_F=0",
            "x:SIM_THR_F=0",
            "1:SIM_THR_F",
            "-1:SIM_MUTE=1",
            "1:SIM_MUTE=3",
        ] {
            assert!(bad.parse::<ScheduledFault>().is_err(), "{bad}");
        }
    }
}
