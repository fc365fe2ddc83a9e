//! A one-pass protobuf writer: fields appended to a buffer in tag order, an embedded message's
//! length prefix back-patched after its body. It writes exactly what prost writes for the same
//! message (proto3: a scalar equal to its default is left out, a set `optional` or message
//! field is always written); the tests of its users check that byte for byte.
//!
//! prost's derive needs no code here but computes every nested message's length again at each
//! level above it; on the recorder's per-tick messages that cost more than the recorder's
//! budget (`swarm bench-record`; BENCHMARKS.md § Recording), so the recorder's encoders are
//! written with this, on the field numbers of the declarations ([`super::proto`],
//! [`super::foxglove`]).

/// Appends protobuf fields to a buffer in one pass.
pub struct Writer<'a>(pub &'a mut Vec<u8>);

/// `v` as a base-128 varint into `out`; returns its length.
fn varint(mut v: u64, out: &mut [u8; 10]) -> usize {
    let mut n = 0;
    while v >= 0x80 {
        out[n] = v as u8 | 0x80;
        v >>= 7;
        n += 1;
    }
    out[n] = v as u8;
    n + 1
}

impl Writer<'_> {
    fn varint(&mut self, v: u64) {
        let mut b = [0u8; 10];
        let n = varint(v, &mut b);
        self.0.extend_from_slice(&b[..n]);
    }

    fn key(&mut self, field: u32, wire: u8) {
        self.varint(((field as u64) << 3) | wire as u64);
    }

    /// A varint field (not written when 0).
    pub fn uint(&mut self, field: u32, v: u64) {
        if v != 0 {
            self.key(field, 0);
            self.varint(v);
        }
    }

    /// A `double` field (not written when +0.0; -0.0 is).
    pub fn double(&mut self, field: u32, v: f64) {
        if v.to_bits() != 0 {
            self.key(field, 1);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A `string` field (not written when empty).
    pub fn bytes(&mut self, field: u32, v: &[u8]) {
        if !v.is_empty() {
            self.key(field, 2);
            self.varint(v.len() as u64);
            self.0.extend_from_slice(v);
        }
    }

    /// A varint field written even when 0 (an `optional` scalar that is set).
    pub fn uint_always(&mut self, field: u32, v: u64) {
        self.key(field, 0);
        self.varint(v);
    }

    /// A `bool` field (written only when true).
    pub fn boolean(&mut self, field: u32, v: bool) {
        self.uint(field, v as u64);
    }

    /// A `fixed32` field (a float's bits; not written when the bits are 0, i.e. +0.0).
    pub fn fixed32(&mut self, field: u32, bits: u32) {
        if bits != 0 {
            self.key(field, 5);
            self.0.extend_from_slice(&bits.to_le_bytes());
        }
    }

    /// An embedded message field (always written, so an empty message is present).
    pub fn message(&mut self, field: u32, body: impl FnOnce(&mut Writer<'_>)) {
        self.key(field, 2);
        let at = self.0.len();
        self.0.push(0);
        body(&mut Writer(self.0));
        let len = self.0.len() - at - 1;
        if len < 0x80 {
            self.0[at] = len as u8;
        } else {
            // A longer length prefix (an entity): make room for it.
            let mut prefix = [0u8; 10];
            let n = varint(len as u64, &mut prefix);
            self.0.splice(at..at + 1, prefix[..n].iter().copied());
        }
    }
}
