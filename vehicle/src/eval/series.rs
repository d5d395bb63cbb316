//! Per-run time series as CSV: what Figures 4–8 plot, one line per control tick, so that
//! any plotting tool can redraw them.

use super::run::Sample;
use std::io::{self, Write};

/// The fixed leading columns (angles, references, errors in ε, θ, ψ order; controls;
/// rotor forces). Weight columns `w0`, `w1`, … follow: ε's, then θ's, then ψ's, as many of
/// each as the controller has (`RunResult::weight_axes`; it2 with the gravity term: 26, 25, 25).
pub const COLUMNS: [&str; 15] = [
    "t",
    "elevation",
    "pitch",
    "travel",
    "elevation_ref",
    "pitch_ref",
    "travel_ref",
    "e_elevation",
    "e_pitch",
    "e_travel",
    "v1",
    "v2",
    "u2",
    "ff",
    "fb",
];

/// Write the samples as CSV with a header line. Units: s, rad, N. Non-finite values are
/// written as `NaN`/`inf`, which common CSV readers accept.
pub fn write_csv(w: &mut impl Write, samples: &[Sample]) -> io::Result<()> {
    let n_weights = samples.first().map_or(0, |s| s.weights.len());
    let mut header = COLUMNS.join(",");
    for i in 0..n_weights {
        header.push_str(&format!(",w{i}"));
    }
    writeln!(w, "{header}")?;
    for s in samples {
        write!(w, "{}", s.t)?;
        let fixed = s
            .angles
            .iter()
            .chain(&s.references)
            .chain(&s.errors)
            .chain(&s.controls)
            .chain(&s.rotors);
        for v in fixed {
            write!(w, ",{v}")?;
        }
        // A controller's weight count is fixed; pad defensively so columns never shift.
        for i in 0..n_weights {
            match s.weights.get(i) {
                Some(v) => write!(w, ",{v}")?,
                None => write!(w, ",")?,
            }
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_rows_line_up() {
        let s = Sample {
            t: 0.01,
            angles: [1.0, 2.0, 3.0],
            references: [4.0, 5.0, 6.0],
            errors: [-3.0, -3.0, -3.0],
            controls: [7.0, 8.0, 9.0],
            rotors: [10.0, 11.0],
            weights: vec![0.5, f64::NAN],
        };
        let mut buf = Vec::new();
        write_csv(&mut buf, &[s.clone(), s]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0].split(',').count(), 17);
        assert!(
            lines[0].starts_with("t,elevation,pitch,travel,") && lines[0].ends_with("ff,fb,w0,w1")
        );
        assert_eq!(lines[1], "0.01,1,2,3,4,5,6,-3,-3,-3,7,8,9,10,11,0.5,NaN");
    }
}
