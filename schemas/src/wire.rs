//! The bus's own codec: the bytes of floe's bincode configuration (fixed-width little-endian
//! integers, `u64` lengths, a `u8` tag for an option, a `u32` index for an enum variant, arrays
//! without a length), written and read field by field without serde's visitor machinery.
//!
//! [`crate::schema_struct`] and [`crate::schema_enum`] implement [`Wire`] for every bus type,
//! so a new field is encoded as soon as it is declared. Serde's path through bincode
//! ([`crate::encode_serde`], [`crate::decode_serde`]) stays the reference: the golden vectors
//! are written by it, `tests/contract.rs` holds this codec to their bytes in both directions,
//! and `tests/fuzz.rs` requires both to take every mutated or arbitrary input to the same bytes
//! or to the same kind of error. `cargo run --release -p floe-schemas --example codec_bench`
//! prints what each costs.
//!
//! Errors follow serde's reading of the same bytes: running out of input is
//! [`CodecError::Truncated`] (also for a length prefix larger than what is left), an invalid
//! bool, option tag, enum index or UTF-8 string is [`CodecError::Garbage`], and so is a string
//! or byte block that would end past [`MAX_SAMPLE_BYTES`] (bincode claims a block against its
//! limit before reading it). A length prefix never allocates more than the remaining input
//! could fill.

use crate::codec::{CodecError, MAX_SAMPLE_BYTES};

/// A cursor over the bytes being decoded.
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// Starts at the first byte.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, pos: 0 }
    }

    /// Bytes read so far.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Bytes left.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    fn short(&self, n: usize) -> CodecError {
        CodecError::Truncated(format!(
            "{n} bytes needed at byte {} of {}",
            self.pos,
            self.bytes.len()
        ))
    }

    /// The next `n` bytes.
    #[inline]
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], CodecError> {
        if n > self.remaining() {
            return Err(self.short(n));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// The next `N` bytes as an array.
    #[inline]
    pub fn array<const N: usize>(&mut self) -> Result<[u8; N], CodecError> {
        self.take(N)
            .map(|s| s.try_into().expect("take gives N bytes"))
    }

    /// A `u64` length prefix, as a count of items.
    #[inline]
    fn length_prefix(&mut self) -> Result<u64, CodecError> {
        Ok(u64::from_le_bytes(self.array()?))
    }
}

/// A value with a wire encoding.
pub trait Wire: Sized {
    /// The fewest bytes an encoded value takes (caps what a length prefix pre-allocates).
    const MIN_BYTES: usize;

    /// Appends the encoding.
    fn put(&self, out: &mut Vec<u8>);

    /// Reads one value.
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError>;

    /// Appends the items of a sequence (after its length); bytes override it with one copy.
    #[inline]
    fn put_seq(items: &[Self], out: &mut Vec<u8>) {
        for x in items {
            x.put(out);
        }
    }

    /// Reads the `len` items of a sequence (after its length); bytes override it with one
    /// copy. Pre-allocates no more than the remaining input could hold.
    #[inline]
    fn get_seq(r: &mut Reader<'_>, len: u64) -> Result<Vec<Self>, CodecError> {
        let fits = (r.remaining() / Self::MIN_BYTES.max(1)) as u64;
        let mut v = Vec::with_capacity(len.min(fits) as usize);
        for _ in 0..len {
            v.push(Self::get(r)?);
        }
        Ok(v)
    }
}

macro_rules! number {
    ($($t:ty),*) => {$(
        impl Wire for $t {
            const MIN_BYTES: usize = std::mem::size_of::<$t>();
            #[inline]
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            #[inline]
            fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
                Ok(<$t>::from_le_bytes(r.array()?))
            }
        }
    )*};
}
number!(u32, u64, i64, f64);

impl Wire for u8 {
    const MIN_BYTES: usize = 1;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        out.push(*self);
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(r.array::<1>()?[0])
    }
    #[inline]
    fn put_seq(items: &[u8], out: &mut Vec<u8>) {
        out.extend_from_slice(items);
    }
    #[inline]
    fn get_seq(r: &mut Reader<'_>, len: u64) -> Result<Vec<u8>, CodecError> {
        // As bincode claims a block against its limit before reading it: a block that would
        // end past the limit is refused as such, one that ends past the input is truncated.
        let n = usize::try_from(len).unwrap_or(usize::MAX);
        if n > MAX_SAMPLE_BYTES.saturating_sub(r.position()) {
            return Err(CodecError::Garbage(format!(
                "a block of {len} bytes at byte {} would end past the {MAX_SAMPLE_BYTES}-byte limit",
                r.position()
            )));
        }
        Ok(r.take(n)?.to_vec())
    }
}

impl Wire for bool {
    const MIN_BYTES: usize = 1;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        out.push(u8::from(*self));
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        match u8::get(r)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(CodecError::Garbage(format!(
                "a bool is 0 or 1, byte {} is {b}",
                r.position() - 1
            ))),
        }
    }
}

impl Wire for String {
    const MIN_BYTES: usize = 8;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        (self.len() as u64).put(out);
        out.extend_from_slice(self.as_bytes());
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let at = r.position();
        let len = r.length_prefix()?;
        let bytes = u8::get_seq(r, len)?;
        String::from_utf8(bytes)
            .map_err(|e| CodecError::Garbage(format!("the string at byte {at}: {e}")))
    }
}

/// Arrays of floats (every array of the bus is one): no length, the items in order, read
/// with one bounds check.
impl<const N: usize> Wire for [f64; N] {
    const MIN_BYTES: usize = N * 8;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        out.reserve(N * 8);
        for x in self {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let bytes = r.take(N * 8)?;
        let mut a = [0.0; N];
        for (x, b) in a.iter_mut().zip(bytes.chunks_exact(8)) {
            *x = f64::from_le_bytes(b.try_into().expect("chunks of 8 bytes"));
        }
        Ok(a)
    }
}

impl<T: Wire> Wire for Vec<T> {
    const MIN_BYTES: usize = 8;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        (self.len() as u64).put(out);
        T::put_seq(self, out);
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let len = r.length_prefix()?;
        T::get_seq(r, len)
    }
}

impl<T: Wire> Wire for Option<T> {
    const MIN_BYTES: usize = 1;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        match self {
            None => out.push(0),
            Some(x) => {
                out.push(1);
                x.put(out);
            }
        }
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        match u8::get(r)? {
            0 => Ok(None),
            1 => Ok(Some(T::get(r)?)),
            b => Err(CodecError::Garbage(format!(
                "an option's tag is 0 or 1, byte {} is {b}",
                r.position() - 1
            ))),
        }
    }
}

/// Encodes `value`; the first allocation is `capacity` bytes.
pub fn to_vec<T: Wire>(value: &T, capacity: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(capacity);
    value.put(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn back<T: Wire>(bytes: &[u8]) -> Result<T, CodecError> {
        T::get(&mut Reader::new(bytes))
    }

    #[test]
    fn primitives_are_little_endian_and_fixed_width() {
        assert_eq!(to_vec(&0x0102_0304_u32, 0), [4, 3, 2, 1]);
        assert_eq!(to_vec(&1.5f64, 0), 1.5f64.to_le_bytes());
        assert_eq!(
            to_vec(&"ab".to_string(), 0),
            [2, 0, 0, 0, 0, 0, 0, 0, b'a', b'b']
        );
        assert_eq!(to_vec(&Some(true), 0), [1, 1]);
        assert_eq!(to_vec(&None::<u8>, 0), [0]);
        assert_eq!(
            to_vec(&[1.0f64, 2.0], 0),
            [1.0f64.to_le_bytes(), 2.0f64.to_le_bytes()].concat()
        );
        assert_eq!(to_vec(&vec![7u8], 0), [1, 0, 0, 0, 0, 0, 0, 0, 7]);
    }

    #[test]
    fn bad_bytes_are_typed_errors() {
        assert!(matches!(
            back::<u64>(&[1, 2]),
            Err(CodecError::Truncated(_))
        ));
        assert!(matches!(back::<bool>(&[2]), Err(CodecError::Garbage(_))));
        assert!(matches!(
            back::<Option<u8>>(&[3, 0]),
            Err(CodecError::Garbage(_))
        ));
        let bad_utf8 = [1, 0, 0, 0, 0, 0, 0, 0, 0xff];
        assert!(matches!(
            back::<String>(&bad_utf8),
            Err(CodecError::Garbage(_))
        ));
        // A length far beyond the input: nothing of that size is allocated. Items run out of
        // input; a block or string is refused at the limit first, as bincode does.
        let huge = u64::MAX.to_le_bytes();
        assert!(matches!(
            back::<Vec<f64>>(&huge),
            Err(CodecError::Truncated(_))
        ));
        assert!(matches!(
            back::<Vec<u8>>(&huge),
            Err(CodecError::Garbage(_))
        ));
        assert!(matches!(back::<String>(&huge), Err(CodecError::Garbage(_))));
        let within_limit = 100u64.to_le_bytes();
        assert!(matches!(
            back::<Vec<u8>>(&within_limit),
            Err(CodecError::Truncated(_))
        ));
    }
}
