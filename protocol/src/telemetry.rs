//! The vehicle's own telemetry items on the wire: the NAMED_VALUE_FLOAT names and the layout of
//! the adapted weights in DEBUG_FLOAT_ARRAY. The vehicle sends with these and ground stations
//! read with them, so a name or a chunk size is written once.

use crate::dialect::DEBUG_FLOAT_ARRAY_DATA;

/// A NAMED_VALUE_FLOAT the vehicle sends with every telemetry burst, in [`NamedValue::ALL`]
/// order. Angles in rad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum NamedValue {
    /// Unwrapped travel ψ (ATTITUDE yaw is wrapped to (−π, π]).
    Travel,
    /// Unwrapped travel target ψ*.
    TravelTarget,
    /// Elevation tracking error e_ε.
    ErrorElevation,
    /// Pitch tracking error e_θ.
    ErrorPitch,
    /// Travel tracking error e_ψ.
    ErrorTravel,
    /// ζ_ε: the running cost of the elevation error (docs/control.md).
    ZetaE,
    /// ζ_c: the running cost of the control effort.
    ZetaC,
    /// Virtual input v₁ (elevation).
    V1,
    /// Virtual input v₂ (travel).
    V2,
    /// Pitch loop output u₂.
    U2,
}

impl NamedValue {
    /// Every name, in the order they are sent.
    pub const ALL: [NamedValue; 10] = [
        NamedValue::Travel,
        NamedValue::TravelTarget,
        NamedValue::ErrorElevation,
        NamedValue::ErrorPitch,
        NamedValue::ErrorTravel,
        NamedValue::ZetaE,
        NamedValue::ZetaC,
        NamedValue::V1,
        NamedValue::V2,
        NamedValue::U2,
    ];

    /// The name field (at most 10 characters).
    pub fn name(self) -> &'static str {
        match self {
            NamedValue::Travel => "TRAVEL",
            NamedValue::TravelTarget => "TRAV_TGT",
            NamedValue::ErrorElevation => "ERR_E",
            NamedValue::ErrorPitch => "ERR_P",
            NamedValue::ErrorTravel => "ERR_T",
            NamedValue::ZetaE => "ZETA_E",
            NamedValue::ZetaC => "ZETA_C",
            NamedValue::V1 => "V1",
            NamedValue::V2 => "V2",
            NamedValue::U2 => "U2",
        }
    }

    /// The item a received name field stands for (surrounding NULs and spaces ignored).
    pub fn from_name(name: &str) -> Option<NamedValue> {
        let name = name.trim_matches(|c: char| c == '\0' || c.is_whitespace());
        NamedValue::ALL.into_iter().find(|v| v.name() == name)
    }
}

pub mod weights {
    //! The adapted weights of the active controller in DEBUG_FLOAT_ARRAY messages.
    //!
    //! Layout: the controller's weights concatenated axis by axis in [`WEIGHT_AXES`] order
    //! (elevation ε, pitch θ, travel ψ: the order of the angles everywhere else), cut into
    //! chunks of [`WEIGHT_CHUNK`] floats. Chunk `k` (from 0) goes out with `array_id = k + 1`
    //! and name [`WEIGHTS_NAME`]; the last chunk is padded with zeros. Each controller has its
    //! own count per axis (it2 with the gravity term on elevation: 26, 25, 25), so the chunks
    //! of one burst are followed by one [`Layout`] message (name [`LAYOUT_NAME`], `array_id`
    //! 0, `data[0..3]` the counts of ε, θ, ψ as whole numbers): the split is read from it,
    //! never guessed from the total.

    use super::DEBUG_FLOAT_ARRAY_DATA;

    /// The DEBUG_FLOAT_ARRAY name field.
    pub const WEIGHTS_NAME: &str = "WEIGHTS";
    /// Floats per message: DEBUG_FLOAT_ARRAY's data field.
    pub const WEIGHT_CHUNK: usize = 58;
    /// Chunks a receiver keeps at most (bounds memory against a sender inventing ids).
    pub const MAX_CHUNKS: usize = 16;

    /// A control axis.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Axis {
        /// Elevation ε.
        Elevation,
        /// Pitch θ.
        Pitch,
        /// Travel ψ.
        Travel,
    }

    /// The order of the axes in the concatenated weights.
    pub const WEIGHT_AXES: [Axis; 3] = [Axis::Elevation, Axis::Pitch, Axis::Travel];

    /// The DEBUG_FLOAT_ARRAY name field of the [`Layout`] message.
    pub const LAYOUT_NAME: &str = "WEIGHT_AX";

    /// How many of the concatenated weights belong to each axis, in [`WEIGHT_AXES`] order.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
    pub struct Layout {
        /// Weights of ε, θ, ψ.
        pub counts: [usize; 3],
    }

    impl Layout {
        /// The layout of ε, θ, ψ weight counts.
        pub fn new(counts: [usize; 3]) -> Self {
            Self { counts }
        }

        /// Every weight of the three axes.
        pub fn total(&self) -> usize {
            self.counts.iter().sum()
        }

        /// `weights` cut per axis (its first [`Layout::total`] entries; padding after them is
        /// ignored), or `None` when it holds fewer.
        pub fn split<'a>(&self, weights: &'a [f64]) -> Option<[(Axis, &'a [f64]); 3]> {
            let [e, p, t] = self.counts;
            let w = weights.get(..self.total())?;
            let (we, rest) = w.split_at(e);
            let (wp, wt) = rest.split_at(p);
            debug_assert_eq!(wt.len(), t);
            let [ae, ap, at] = WEIGHT_AXES;
            Some([(ae, we), (ap, wp), (at, wt)])
        }

        /// The message announcing this layout (stamped `time_usec`).
        pub fn message(&self, time_usec: u64) -> DEBUG_FLOAT_ARRAY_DATA {
            let mut data = [0.0f32; WEIGHT_CHUNK];
            for (d, n) in data.iter_mut().zip(self.counts) {
                *d = n as f32;
            }
            DEBUG_FLOAT_ARRAY_DATA {
                time_usec,
                array_id: 0,
                name: LAYOUT_NAME.into(),
                data,
            }
        }

        /// The layout a received message announces, or `None` if it is not a layout message
        /// or its counts are not whole numbers within what a receiver keeps
        /// ([`MAX_CHUNKS`] chunks).
        pub fn from_message(d: &DEBUG_FLOAT_ARRAY_DATA) -> Option<Self> {
            let name = d.name.to_str().unwrap_or("").trim();
            if name != LAYOUT_NAME || d.array_id != 0 {
                return None;
            }
            let mut counts = [0usize; 3];
            for (c, x) in counts.iter_mut().zip(d.data) {
                let ok = x >= 0.0 && x.fract() == 0.0 && x <= (MAX_CHUNKS * WEIGHT_CHUNK) as f32;
                if !ok {
                    return None;
                }
                *c = x as usize;
            }
            let layout = Self { counts };
            (layout.total() <= MAX_CHUNKS * WEIGHT_CHUNK).then_some(layout)
        }
    }

    /// The messages of one burst: the chunks of `weights`, then the `layout` message
    /// (nothing when there are no weights). `layout` is the split of `weights`.
    pub fn messages(
        layout: &Layout,
        weights: &[f64],
        time_usec: u64,
    ) -> Vec<DEBUG_FLOAT_ARRAY_DATA> {
        let mut out = chunks(weights, time_usec);
        if !out.is_empty() {
            out.push(layout.message(time_usec));
        }
        out
    }

    /// The messages carrying `weights` (stamped `time_usec`).
    pub fn chunks(weights: &[f64], time_usec: u64) -> Vec<DEBUG_FLOAT_ARRAY_DATA> {
        weights
            .chunks(WEIGHT_CHUNK)
            .enumerate()
            .map(|(i, chunk)| {
                let mut data = [0.0f32; WEIGHT_CHUNK];
                for (d, w) in data.iter_mut().zip(chunk) {
                    *d = *w as f32;
                }
                DEBUG_FLOAT_ARRAY_DATA {
                    time_usec,
                    array_id: i as u16 + 1,
                    name: WEIGHTS_NAME.into(),
                    data,
                }
            })
            .collect()
    }

    /// Where one received message's floats go: the index of its first weight, or `None` if it
    /// is not a weights chunk (another name, `array_id` 0) or beyond [`MAX_CHUNKS`].
    pub fn offset(d: &DEBUG_FLOAT_ARRAY_DATA) -> Option<usize> {
        let name = d.name.to_str().unwrap_or("").trim();
        if name != WEIGHTS_NAME || d.array_id == 0 || usize::from(d.array_id) > MAX_CHUNKS {
            return None;
        }
        Some(usize::from(d.array_id - 1) * WEIGHT_CHUNK)
    }
}

#[cfg(test)]
mod tests {
    use super::weights::{Axis, Layout, WEIGHT_CHUNK, chunks, messages, offset};
    use super::*;

    #[test]
    fn names_round_trip_and_fit_the_field() {
        for v in NamedValue::ALL {
            assert!(v.name().len() <= 10, "{v:?}");
            assert_eq!(NamedValue::from_name(v.name()), Some(v));
        }
        assert_eq!(
            NamedValue::from_name("TRAVEL\0\0\0\0"),
            Some(NamedValue::Travel)
        );
        assert_eq!(NamedValue::from_name("BAD"), None);
    }

    #[test]
    fn weights_chunk_and_reassemble() {
        let w: Vec<f64> = (0..70).map(f64::from).collect();
        let msgs = chunks(&w, 5);
        assert_eq!(msgs.len(), 2);
        let mut back = vec![0.0; 2 * WEIGHT_CHUNK];
        for m in &msgs {
            let at = offset(m).expect("a weights chunk");
            for (b, d) in back[at..].iter_mut().zip(m.data) {
                *b = f64::from(d);
            }
        }
        assert_eq!(&back[..70], w.as_slice());
        assert!(back[70..].iter().all(|x| *x == 0.0), "padding");
        let mut other = msgs[0].clone();
        other.array_id = 0;
        assert_eq!(offset(&other), None);
        other.array_id = 17;
        assert_eq!(offset(&other), None, "beyond the bound");
    }

    #[test]
    fn a_26_25_25_layout_travels_and_splits_the_weights() {
        let w: Vec<f64> = (0..76).map(f64::from).collect();
        let layout = Layout::new([26, 25, 25]);
        let msgs = messages(&layout, &w, 9);
        assert_eq!(msgs.len(), 3, "two chunks and the layout");
        assert!(msgs.iter().take(2).all(|m| offset(m).is_some()));
        assert_eq!(offset(&msgs[2]), None, "the layout is not a chunk");
        let back = Layout::from_message(&msgs[2]).expect("a layout message");
        assert_eq!(back, layout);
        assert_eq!(
            Layout::from_message(&msgs[0]),
            None,
            "a chunk is not a layout"
        );
        // The receiver's buffer holds the last chunk's padding: cut at the total.
        let mut padded = w.clone();
        padded.resize(2 * WEIGHT_CHUNK, 0.0);
        let [(ae, e), (ap, p), (at, t)] = back.split(&padded).expect("enough weights");
        assert_eq!((ae, ap, at), (Axis::Elevation, Axis::Pitch, Axis::Travel));
        assert_eq!((e.len(), p.len(), t.len()), (26, 25, 25));
        assert_eq!((e[25], p[0], t[0], t[24]), (25.0, 26.0, 51.0, 75.0));
        assert!(
            back.split(&w[..75]).is_none(),
            "fewer weights than the layout"
        );
        assert!(messages(&Layout::default(), &[], 1).is_empty());
    }

    #[test]
    fn a_bad_layout_message_is_refused() {
        let good = Layout::new([3, 2, 1]).message(0);
        for bad in [-1.0, 0.5, f32::NAN, 1e9] {
            let mut m = good.clone();
            m.data[1] = bad;
            assert_eq!(Layout::from_message(&m), None, "{bad}");
        }
        let mut m = good.clone();
        m.array_id = 1;
        assert_eq!(Layout::from_message(&m), None);
        let mut m = good;
        m.data[0] = (16 * WEIGHT_CHUNK) as f32;
        assert_eq!(Layout::from_message(&m), None, "more than a receiver keeps");
    }
}
