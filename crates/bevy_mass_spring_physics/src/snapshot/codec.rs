//! The byte format of a snapshot: little-endian fields after a magic, a version and the
//! dimension, closed by an FNV-1a checksum of everything before it. Floats are stored as their
//! bits, so a restored state is the saved one exactly; a truncated or altered file is refused
//! with the reason, never half read.

use super::SnapshotError;

/// The first eight bytes of every snapshot file.
pub(crate) const MAGIC: &[u8; 8] = b"MSSNAPSH";

/// The format's version: bumped whenever a field is added, so an old file is refused by name.
pub const SNAPSHOT_VERSION: u32 = 2;

/// FNV-1a over `bytes` (64 bits): detects a flipped or missing byte.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_extend(FNV_BASIS, bytes)
}

/// FNV-1a's starting state.
pub const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a continued from state `h` (a hash of the bytes before): the hash of a stream written
/// piece by piece.
pub fn fnv1a_extend(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Appends fields to a buffer.
#[derive(Default)]
pub(crate) struct Writer {
    pub(crate) bytes: Vec<u8>,
}

impl Writer {
    pub(crate) fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    pub(crate) fn bool(&mut self, v: bool) {
        self.u8(v as u8);
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    pub(crate) fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    pub(crate) fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    pub(crate) fn str(&mut self, s: &str) {
        self.len(s.len());
        self.bytes.extend_from_slice(s.as_bytes());
    }
    pub(crate) fn option<T>(&mut self, v: Option<T>, mut some: impl FnMut(&mut Self, T)) {
        match v {
            None => self.u8(0),
            Some(v) => {
                self.u8(1);
                some(self, v);
            }
        }
    }
    pub(crate) fn opt_f32(&mut self, v: Option<f32>) {
        self.option(v, |w, v| w.f32(v));
    }
    /// Closes the buffer with its checksum.
    pub(crate) fn finish(mut self) -> Vec<u8> {
        let sum = fnv1a(&self.bytes);
        self.u64(sum);
        self.bytes
    }
}

/// Reads fields back, each one checked against the end of the buffer.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// Checks the checksum at the end of `bytes` and reads the fields before it.
    pub(crate) fn new(bytes: &'a [u8]) -> Result<Self, SnapshotError> {
        if bytes.len() < MAGIC.len() + 8 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(SnapshotError::NotASnapshot);
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        let sum = u64::from_le_bytes(sum.try_into().expect("8 bytes"));
        if fnv1a(body) != sum {
            return Err(SnapshotError::Corrupt(
                "checksum mismatch (truncated or altered)".into(),
            ));
        }
        Ok(Reader {
            bytes: body,
            at: MAGIC.len(),
        })
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], SnapshotError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len());
        let end = end.ok_or_else(|| SnapshotError::Corrupt(format!("ends inside {what}")))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    pub(crate) fn u8(&mut self, what: &str) -> Result<u8, SnapshotError> {
        Ok(self.take(1, what)?[0])
    }
    pub(crate) fn bool(&mut self, what: &str) -> Result<bool, SnapshotError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(SnapshotError::Corrupt(format!(
                "{what}: {b} is not a boolean"
            ))),
        }
    }
    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, SnapshotError> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4 bytes"),
        ))
    }
    pub(crate) fn u64(&mut self, what: &str) -> Result<u64, SnapshotError> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8 bytes"),
        ))
    }
    pub(crate) fn f32(&mut self, what: &str) -> Result<f32, SnapshotError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    pub(crate) fn f64(&mut self, what: &str) -> Result<f64, SnapshotError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// A count of items of at least `item_bytes` each: never more than the bytes left can hold,
    /// so a corrupt length cannot make the reader allocate without bound.
    pub(crate) fn len(&mut self, item_bytes: usize, what: &str) -> Result<usize, SnapshotError> {
        let n = self.u64(what)?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(item_bytes.max(1) as u64) > left {
            return Err(SnapshotError::Corrupt(format!(
                "{what}: {n} items cannot fit in the {left} bytes left"
            )));
        }
        Ok(n as usize)
    }
    pub(crate) fn str(&mut self, what: &str) -> Result<String, SnapshotError> {
        let n = self.len(1, what)?;
        let bytes = self.take(n, what)?;
        String::from_utf8(bytes.to_vec())
            .map_err(|_| SnapshotError::Corrupt(format!("{what} is not UTF-8")))
    }
    pub(crate) fn option<T>(
        &mut self,
        what: &str,
        some: impl FnOnce(&mut Self) -> Result<T, SnapshotError>,
    ) -> Result<Option<T>, SnapshotError> {
        match self.u8(what)? {
            0 => Ok(None),
            1 => some(self).map(Some),
            b => Err(SnapshotError::Corrupt(format!(
                "{what}: bad option tag {b}"
            ))),
        }
    }
    pub(crate) fn opt_f32(&mut self, what: &str) -> Result<Option<f32>, SnapshotError> {
        self.option(what, |r| r.f32(what))
    }
    /// Fails unless every byte was read.
    pub(crate) fn end(&self) -> Result<(), SnapshotError> {
        if self.at == self.bytes.len() {
            Ok(())
        } else {
            Err(SnapshotError::Corrupt(format!(
                "{} bytes after the last field",
                self.bytes.len() - self.at
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip_and_damage_is_named() {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(MAGIC);
        w.f32(-0.0);
        w.f32(f32::MIN_POSITIVE / 3.0);
        w.str("chain[3]");
        w.opt_f32(None);
        w.opt_f32(Some(2.5));
        let bytes = w.finish();
        let mut r = Reader::new(&bytes).unwrap();
        assert_eq!(r.f32("a").unwrap().to_bits(), (-0.0f32).to_bits());
        assert_eq!(
            r.f32("b").unwrap().to_bits(),
            (f32::MIN_POSITIVE / 3.0).to_bits()
        );
        assert_eq!(r.str("c").unwrap(), "chain[3]");
        assert_eq!(r.opt_f32("d").unwrap(), None);
        assert_eq!(r.opt_f32("e").unwrap(), Some(2.5));
        r.end().unwrap();
        // Every truncation and every flipped byte is refused, never misread.
        for cut in 0..bytes.len() {
            assert!(Reader::new(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        for at in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            assert!(Reader::new(&bad).is_err(), "flip at {at}");
        }
    }
}
