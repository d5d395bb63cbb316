//! Reading a fuzzer's bytes as a sequence of records; running out of bytes ends the input
//! (never a panic), so every byte string is a valid input.

/// A cursor over the fuzzer's bytes.
#[derive(Debug)]
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    /// A cursor at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }

    /// Whether everything was read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// The next byte, if any.
    pub fn u8(&mut self) -> Option<u8> {
        let b = *self.data.get(self.pos)?;
        self.pos += 1;
        Some(b)
    }

    /// The next little-endian u16, if two bytes remain.
    pub fn u16(&mut self) -> Option<u16> {
        let lo = self.u8()?;
        let hi = self.u8()?;
        Some(u16::from_le_bytes([lo, hi]))
    }

    /// Up to `n` next bytes (fewer at the end).
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let end = self.pos.saturating_add(n).min(self.data.len());
        let out = &self.data[self.pos..end];
        self.pos = end;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_out_of_bytes_is_not_an_error() {
        let mut b = Bytes::new(&[1, 2, 3]);
        assert_eq!(b.u16(), Some(0x0201));
        assert_eq!(b.take(10), &[3]);
        assert!(b.is_empty());
        assert_eq!(b.u8(), None);
        assert_eq!(b.u16(), None);
        assert!(b.take(5).is_empty());
    }
}
