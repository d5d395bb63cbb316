//! Plausibility checks on a plant that answers on time but may not be telling the truth:
//! an encoder whose count froze, and an attitude that cannot be held (a rotor that lost
//! thrust). The link-level failures (dead, stale, dropout) are found by the HIL plant
//! itself; these need the control errors, so the control loop feeds them each tick.
//!
//! - **Frozen encoder**: an axis whose reading has not changed by a single count for
//!   [`FREEZE_S`] while its tracking error stayed above [`FREEZE_ERROR`] the whole time, away
//!   from a mechanical stop. A real axis pushed that hard moves (the controller drives any
//!   persistent error); resting on a stop (the rig on its table, pitch against its stop) is
//!   the one legitimate way to stand still with an error, so it is excluded.
//! - **Tracking lost**: |elevation or pitch error| above [`LOST_ERROR`] for [`LOST_S`].
//!   The reference filter keeps errors of a healthy flight far below that; a lost rotor
//!   (pitch torque only one way) exceeds it within a second.
//!
//! Pure: time is the plant's, passed in.

use super::{AXES, PlantError};
use heli_sim::Stops;

/// A frozen encoder is declared after this long, s.
pub const FREEZE_S: f64 = 1.0;
/// ... with a tracking error above this on the axis all along, rad.
pub const FREEZE_ERROR: f64 = 0.05;
/// Tracking is declared lost after this long, s.
pub const LOST_S: f64 = 2.0;
/// ... with |elevation or pitch error| above this all along, rad (20°).
pub const LOST_ERROR: f64 = 0.35;
/// An axis within this of a stop counts as resting on it, rad (a few encoder counts).
const AT_STOP: f64 = 0.005;

/// The checks' memory.
#[derive(Debug, Clone, Default)]
pub struct Monitor {
    stops: Option<Stops>,
    last: Option<[f64; 3]>,
    unchanged_since: [f64; 3],
    error_since: [Option<f64>; 3],
    lost_since: Option<f64>,
}

impl Monitor {
    /// Checks for a plant with these stops.
    pub fn new(stops: Option<Stops>) -> Self {
        Self {
            stops,
            ..Self::default()
        }
    }

    fn at_stop(&self, axis: usize, angle: f64) -> bool {
        let Some(s) = &self.stops else { return false };
        let (lo, hi) = match axis {
            0 => (s.elevation_min, s.elevation_max),
            1 => (s.pitch_min, s.pitch_max),
            _ => return false,
        };
        angle <= lo + AT_STOP || angle >= hi - AT_STOP
    }

    /// One tick at plant time `t`: measured angles (ε, θ, ψ), the controller's errors
    /// e = x − x* (ε, θ, ψ), and whether the rotors run. Disarmed, the memory restarts.
    pub fn check(
        &mut self,
        t: f64,
        angles: [f64; 3],
        errors: [f64; 3],
        armed: bool,
    ) -> Option<PlantError> {
        let last = self.last.replace(angles);
        if !armed {
            self.unchanged_since = [t; 3];
            self.error_since = [None; 3];
            self.lost_since = None;
            return None;
        }
        for i in 0..3 {
            // Exact comparison on purpose: a quantised reading either moved a count or not.
            if last.is_none_or(|l| l[i] != angles[i]) {
                self.unchanged_since[i] = t;
            }
            if errors[i].abs() > FREEZE_ERROR {
                self.error_since[i].get_or_insert(t);
            } else {
                self.error_since[i] = None;
            }
            let still = t - self.unchanged_since[i];
            let pushed = self.error_since[i].map_or(0.0, |s| t - s);
            if still >= FREEZE_S && pushed >= FREEZE_S && !self.at_stop(i, angles[i]) {
                return Some(PlantError::Frozen {
                    axis: AXES[i],
                    seconds: still,
                    error: errors[i],
                });
            }
        }
        let worst = errors[0].abs().max(errors[1].abs());
        if worst > LOST_ERROR || worst.is_nan() {
            let since = *self.lost_since.get_or_insert(t);
            if t - since >= LOST_S {
                return Some(PlantError::TrackingLost {
                    error: worst,
                    seconds: t - since,
                });
            }
        } else {
            self.lost_since = None;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(
        m: &mut Monitor,
        from: f64,
        secs: f64,
        f: impl Fn(f64) -> ([f64; 3], [f64; 3]),
    ) -> Option<(f64, PlantError)> {
        let n = (secs / 0.01).round() as usize;
        (0..n).find_map(|k| {
            let t = from + k as f64 * 0.01;
            let (a, e) = f(t);
            m.check(t, a, e, true).map(|x| (t, x))
        })
    }

    #[test]
    fn a_frozen_travel_encoder_is_found_within_a_second_of_the_push() {
        let mut m = Monitor::new(None);
        // Healthy: travel moves while the error is large.
        assert!(run(&mut m, 0.0, 3.0, |t| ([0.1, 0.0, t], [0.0, 0.0, 0.2])).is_none());
        // Frozen at 3 s with the error still large.
        let (t, e) = run(&mut m, 3.0, 3.0, |_| ([0.1, 0.0, 3.0], [0.0, 0.0, 0.2])).unwrap();
        assert!(
            matches!(e, PlantError::Frozen { axis: "travel", .. }),
            "{e}"
        );
        assert!((t - 4.0).abs() < 0.02, "{t}");
    }

    #[test]
    fn resting_on_a_stop_or_hovering_still_is_not_a_frozen_encoder() {
        let stops = Stops {
            elevation_min: -0.48,
            elevation_max: 0.6283,
            pitch_min: -0.5585,
            pitch_max: 0.5585,
        };
        let mut m = Monitor::new(Some(stops));
        // On the table with a growing elevation error (waiting to lift).
        assert!(run(&mut m, 0.0, 3.0, |_| ([-0.48, 0.0, 0.0], [-0.3, 0.0, 0.0])).is_none());
        // Hovering on target: the same count for seconds, small errors.
        assert!(
            run(&mut m, 3.0, 5.0, |_| (
                [0.3, 0.0, 1.0],
                [0.001, 0.002, 0.001]
            ))
            .is_none()
        );
    }

    #[test]
    fn a_lost_rotor_shows_as_lost_tracking_after_two_seconds() {
        let mut m = Monitor::new(None);
        let (t, e) = run(&mut m, 0.0, 5.0, |t| ([-t, t, 0.0], [-t, 0.5, 0.0])).unwrap();
        assert!(matches!(e, PlantError::TrackingLost { .. }), "{e}");
        assert!((t - 2.0).abs() < 0.02, "{t}");
        // Disarming clears the memory.
        assert!(m.check(5.0, [0.0; 3], [1.0; 3], false).is_none());
        assert!(m.check(5.01, [0.0; 3], [1.0; 3], true).is_none());
    }
}
