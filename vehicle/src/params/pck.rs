//! `@PARAM/param.pck`: the parameter set in ArduPilot's packed format, which MAVProxy
//! (`param ftp`) and QGroundControl download over MAVLink FTP instead of one PARAM_VALUE per
//! parameter.
//!
//! Layout (little endian), as MAVProxy's `param_ftp.py` decodes it:
//! - header: magic u16 (0x671b; 0x671c when defaults are included), count u16, total u16;
//! - per parameter: `type | flags << 4` u8 (type 4 = float; flag 1 = a default follows),
//!   `(name_len - 1) << 4 | common_len` u8, the name bytes after the `common_len` bytes it
//!   shares with the previous name, the value, and with the flag its default.
//!
//! Every parameter is a float here, as it is in PARAM_VALUE (MAV_PARAM_TYPE_REAL32). With
//! defaults (`?withdefaults=1`, what MAVProxy asks for) a default is written only where it
//! differs from the value, as ArduPilot does. The order is the PARAM_VALUE index order.

use super::store::ParamStore;

/// Magic of a file without defaults.
pub const MAGIC: u16 = 0x671b;
/// Magic of a file with defaults.
pub const MAGIC_WITH_DEFAULTS: u16 = 0x671c;
/// Type code of a 32-bit float.
const TYPE_FLOAT: u8 = 4;
/// Flag: a default follows the value.
const FLAG_DEFAULT: u8 = 1;

/// The packed file of (name, value, default) entries. Names must be 1..=16 ASCII bytes
/// (the table guarantees it); a longer name is cut to 16.
pub fn encode(entries: &[(&str, f32, f32)], with_defaults: bool) -> Vec<u8> {
    let n = entries.len().min(usize::from(u16::MAX)) as u16;
    let magic = if with_defaults {
        MAGIC_WITH_DEFAULTS
    } else {
        MAGIC
    };
    let mut out = Vec::with_capacity(6 + entries.len() * 14);
    for v in [magic, n, n] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let mut last: &[u8] = &[];
    for (name, value, default) in entries.iter().take(usize::from(n)) {
        let name = &name.as_bytes()[..name.len().min(16)];
        // At least one byte of the name is written (name_len >= 1), and the shared prefix
        // fits its 4 bits.
        let common = name
            .iter()
            .zip(last)
            .take_while(|(a, b)| a == b)
            .count()
            .min(name.len().saturating_sub(1))
            .min(15);
        let has_default = with_defaults && value.to_bits() != default.to_bits();
        let flags = if has_default { FLAG_DEFAULT } else { 0 };
        out.push(TYPE_FLOAT | flags << 4);
        out.push(((name.len() - common - 1) as u8) << 4 | common as u8);
        out.extend_from_slice(&name[common..]);
        out.extend_from_slice(&value.to_le_bytes());
        if has_default {
            out.extend_from_slice(&default.to_le_bytes());
        }
        last = name;
    }
    out
}

/// The file for the values in force in `store` (`with_defaults`: also their defaults).
pub fn param_pck(store: &ParamStore, with_defaults: bool) -> Vec<u8> {
    let mut defaults = store.clone();
    defaults.reset();
    let entries: Vec<(&str, f32, f32)> = (0..store.len())
        .filter_map(|i| {
            let def = store.def(i)?;
            let v = store.value(i)? as f32;
            let d = defaults.value(i).unwrap_or(f64::from(v)) as f32;
            Some((def.name.as_str(), v, d))
        })
        .collect();
    encode(&entries, with_defaults)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A decoder written from MAVProxy's `ftp_param_decode`, to check ours against.
    fn decode(data: &[u8]) -> Option<Vec<(String, f32, Option<f32>)>> {
        let magic = u16::from_le_bytes([data[0], data[1]]);
        let total = u16::from_le_bytes([data[4], data[5]]);
        let with_defaults = magic == MAGIC_WITH_DEFAULTS;
        let mut i = 6;
        let mut last = Vec::new();
        let mut out = Vec::new();
        while i < data.len() {
            if data[i] == 0 {
                i += 1;
                continue;
            }
            let (t, l) = (data[i], data[i + 1]);
            if t & 0x0f != TYPE_FLOAT {
                return None;
            }
            let has_default = with_defaults && (t >> 4) & 1 == 1;
            let name_len = usize::from(l >> 4) + 1;
            let common = usize::from(l & 0x0f);
            let mut name = last[..common].to_vec();
            name.extend_from_slice(&data[i + 2..i + 2 + name_len]);
            i += 2 + name_len;
            let f = |at: usize| {
                f32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]])
            };
            let v = f(i);
            i += 4;
            let d = if has_default {
                i += 4;
                Some(f(i - 4))
            } else {
                None
            };
            out.push((String::from_utf8(name.clone()).ok()?, v, d));
            last = name;
        }
        (out.len() == usize::from(total)).then_some(out)
    }

    #[test]
    fn shared_prefixes_are_compressed_and_decode_back() {
        let e = [
            ("IT2_E_K", 1.5, 1.5),
            ("IT2_E_KD", 2.0, 3.0),
            ("IT2_P_K", -4.0, -4.0),
            ("X", 0.0, 0.0),
            ("IT2_E_K", 7.0, 7.0),
        ];
        let bytes = encode(&e, true);
        assert_eq!(&bytes[..6], &[0x1c, 0x67, 5, 0, 5, 0]);
        // "IT2_E_KD" shares "IT2_E_K" with the one before: one name byte written.
        assert_eq!(bytes[6 + 2 + 7 + 4], 4 | 1 << 4);
        assert_eq!(bytes[6 + 2 + 7 + 4 + 1], 7);
        let back = decode(&bytes).expect("decodes");
        assert_eq!(back.len(), 5);
        assert_eq!(back[1], ("IT2_E_KD".to_string(), 2.0, Some(3.0)));
        assert_eq!(back[0].2, None, "equal default is not written");
        assert_eq!(back[4].0, "IT2_E_K");
        let plain = decode(&encode(&e, false)).expect("decodes");
        assert!(plain.iter().all(|p| p.2.is_none()));
    }

    #[test]
    fn whole_table_packs_with_every_value() {
        let store = ParamStore::default();
        let back = decode(&param_pck(&store, false)).expect("decodes");
        assert_eq!(back.len(), store.len());
        for (i, (name, v, _)) in back.iter().enumerate() {
            assert_eq!(store.def(i).map(|d| d.name.as_str()), Some(name.as_str()));
            assert_eq!(store.value(i).map(|x| x as f32), Some(*v));
        }
    }

    #[test]
    fn changed_value_carries_its_default() {
        let mut store = ParamStore::default();
        let i = store.index_of("FS_GCS_TIMEOUT").expect("exists");
        let before = store.value(i).expect("value");
        store.set(i, before + 1.0).expect("accepted");
        let back = decode(&param_pck(&store, true)).expect("decodes");
        assert_eq!(back[i].2, Some(before as f32));
        assert_eq!(back.iter().filter(|p| p.2.is_some()).count(), 1);
    }
}
