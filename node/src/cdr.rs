//! ROS 2's wire encoding: OMG CDR (XCDR1, little-endian) behind the 4-byte
//! encapsulation header `00 01 00 00`.
//!
//! Every primitive of size `n` is aligned to a multiple of `n` counted from
//! the first byte after the header; a string is a `u32` length that counts
//! its terminating NUL, the bytes and the NUL; a sequence is a `u32` count
//! and its elements. The reader never panics and never allocates more than
//! the payload can hold: every length is checked against the bytes left.

use crate::error::NodeError;

/// The encapsulation header of little-endian plain CDR (`CDR_LE`).
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Reads one message's fields in order.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> CdrReader<'a> {
    /// A reader over `payload` (header included) of a message of type
    /// `what`. Errors: shorter than the header, an encapsulation other than
    /// `CDR_LE` (big-endian and XCDR2 are not read).
    pub fn new(payload: &'a [u8], what: &'static str) -> Result<Self, NodeError> {
        let Some((head, body)) = payload.split_first_chunk::<4>() else {
            return Err(NodeError::Cdr {
                what,
                offset: 0,
                message: format!("{} bytes: shorter than the 4-byte header", payload.len()),
            });
        };
        if head[..2] != CDR_LE[..2] {
            return Err(NodeError::Cdr {
                what,
                offset: 0,
                message: format!(
                    "encapsulation {:02x} {:02x}: only CDR_LE (00 01) is read",
                    head[0], head[1]
                ),
            });
        }
        Ok(Self { body, pos: 0, what })
    }

    fn error(&self, message: String) -> NodeError {
        NodeError::Cdr {
            what: self.what,
            offset: self.pos + 4,
            message,
        }
    }

    /// The next `n` bytes after aligning to `align`.
    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], NodeError> {
        let start = self.pos.div_ceil(align) * align;
        let end = start.checked_add(n).filter(|&e| e <= self.body.len());
        let Some(end) = end else {
            return Err(self.error(format!(
                "needs {n} more bytes, {} left",
                self.body.len().saturating_sub(start)
            )));
        };
        self.pos = end;
        Ok(&self.body[start..end])
    }

    /// A `u8`.
    pub fn u8(&mut self) -> Result<u8, NodeError> {
        Ok(self.take(1, 1)?[0])
    }

    /// An `i8`.
    pub fn i8(&mut self) -> Result<i8, NodeError> {
        Ok(self.u8()? as i8)
    }

    /// A `u32`.
    pub fn u32(&mut self) -> Result<u32, NodeError> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// An `i32`.
    pub fn i32(&mut self) -> Result<i32, NodeError> {
        Ok(self.u32()? as i32)
    }

    /// An `f32`.
    pub fn f32(&mut self) -> Result<f32, NodeError> {
        Ok(f32::from_bits(self.u32()?))
    }

    /// An `f64`.
    pub fn f64(&mut self) -> Result<f64, NodeError> {
        let b = self.take(8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    /// `K` consecutive `f64` (a fixed-size array).
    pub fn f64s<const K: usize>(&mut self) -> Result<[f64; K], NodeError> {
        let mut a = [0.0; K];
        for v in &mut a {
            *v = self.f64()?;
        }
        Ok(a)
    }

    /// A sequence's element count, checked against the bytes left for
    /// elements of `elem` bytes each.
    pub fn count(&mut self, elem: usize) -> Result<usize, NodeError> {
        let n = self.u32()? as usize;
        let left = self.body.len() - self.pos;
        if n.saturating_mul(elem) > left {
            return Err(self.error(format!("sequence of {n} x {elem} bytes, {left} bytes left")));
        }
        Ok(n)
    }

    /// A string (UTF-8, NUL-terminated).
    pub fn string(&mut self) -> Result<String, NodeError> {
        let n = self.count(1)?;
        if n == 0 {
            return Err(self.error("string of length 0 (no NUL)".into()));
        }
        let bytes = self.take(n, 1)?;
        let (text, nul) = bytes.split_at(n - 1);
        if nul != [0] {
            return Err(self.error("string not NUL-terminated".into()));
        }
        String::from_utf8(text.to_vec()).map_err(|e| self.error(format!("string: {e}")))
    }

    /// A sequence of `i8` (e.g. an occupancy grid's cells).
    pub fn i8_seq(&mut self) -> Result<Vec<i8>, NodeError> {
        let n = self.count(1)?;
        Ok(self.take(n, 1)?.iter().map(|&b| b as i8).collect())
    }

    /// A sequence of `f32` (e.g. a scan's ranges).
    pub fn f32_seq(&mut self) -> Result<Vec<f32>, NodeError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.f32()).collect()
    }

    /// Ends the message: only the padding of the last field (fewer than 4
    /// bytes) may be left.
    pub fn finish(self) -> Result<(), NodeError> {
        let left = self.body.len() - self.pos;
        if left >= 4 {
            return Err(self.error(format!("{left} bytes after the message's last field")));
        }
        Ok(())
    }
}

/// Writes one message's fields in order (the inverse of [`CdrReader`]).
#[derive(Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// A writer with the `CDR_LE` header written.
    pub fn new() -> Self {
        Self {
            buf: CDR_LE.to_vec(),
        }
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// A `u8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    /// A `u32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// An `i32`.
    pub fn i32(&mut self, v: i32) {
        self.u32(v as u32);
    }

    /// An `f32`.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }

    /// An `f64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Consecutive `f64` (a fixed-size array).
    pub fn f64s(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }

    /// A sequence length (saturated at `u32::MAX`).
    fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// A string.
    pub fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// A sequence of `i8`.
    pub fn i8_seq(&mut self, v: &[i8]) {
        self.len(v.len());
        self.buf.extend(v.iter().map(|&b| b as u8));
    }

    /// A sequence of `f32`.
    pub fn f32_seq(&mut self, v: &[f32]) {
        self.len(v.len());
        for &x in v {
            self.f32(x);
        }
    }

    /// The payload (header included).
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}
