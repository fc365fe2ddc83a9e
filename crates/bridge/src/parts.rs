//! Messages larger than Zenoh's low-latency transport carries, split into parts on the way out
//! and put back together on the way in. That transport writes each message as one frame of at
//! most a batch (64 KiB) and cannot fragment; a map of thousands of obstacles, or a tick of a
//! very large swarm, is larger ([`crate::MAX_MESSAGE`]).
//!
//! A split message goes out as consecutive puts on its own key, each part at most
//! [`crate::MAX_MESSAGE`] bytes, with [`wire::part_attachment`]: the sender's marker and send
//! time (the same for every part of one message) and the part's index and the part count.
//! Zenoh's unicast link is one ordered, reliable TCP stream, so the parts of a message
//! arrive in order and whole, unless the link is cut. Guarantees of [`Reassembly`]:
//! - a message is handed on only when every part came, in order, with one send time and
//!   one count; anything else (a missing part after a cut link, a part of another message
//!   in between) drops the partial message, and the next resend of the service brings it
//!   whole (tick, map and oracle are resent after [`crate::RESEND_AFTER`]);
//! - partial messages are kept per sender and service, and at most [`MAX_PARTS`] parts each,
//!   so a faulty peer cannot make it grow without bound.
//!
//! Pure bookkeeping: no I/O.

use std::collections::BTreeMap;

use super::wire;

/// The most parts a message may have: with [`crate::MAX_MESSAGE`] per part, about 64 MiB.
pub const MAX_PARTS: u32 = 1024;

/// The parts of `bytes` at most `max` bytes each (one part when it fits).
pub fn split(bytes: &[u8], max: usize) -> impl Iterator<Item = &[u8]> {
    bytes.chunks(max.max(1))
}

/// One part as it came: the sender, its send time, the part's place and its bytes.
#[derive(Debug, Clone, Copy)]
pub struct Part<'a> {
    pub origin: u64,
    pub sent_ns: u64,
    pub index: u32,
    pub count: u32,
    pub bytes: &'a [u8],
}

struct Partial {
    sent_ns: u64,
    count: u32,
    next: u32,
    bytes: Vec<u8>,
}

/// The messages being put back together, by (sender, service index).
#[derive(Default)]
pub struct Reassembly {
    partial: BTreeMap<(u64, usize), Partial>,
    /// Partial messages dropped because a part was missing or out of place.
    pub dropped: u64,
}

impl Reassembly {
    /// Adds `part` of a message of service `service` (an index); returns the whole message
    /// when this was its last part.
    pub fn add(&mut self, service: usize, part: Part<'_>) -> Option<Vec<u8>> {
        let key = (part.origin, service);
        if part.count < 2 || part.count > MAX_PARTS || part.index >= part.count {
            self.drop_partial(key);
            return None;
        }
        if part.index == 0 {
            if self.partial.remove(&key).is_some() {
                self.dropped += 1;
            }
            self.partial.insert(
                key,
                Partial {
                    sent_ns: part.sent_ns,
                    count: part.count,
                    next: 0,
                    bytes: Vec::new(),
                },
            );
        }
        let fits = self.partial.get(&key).is_some_and(|p| {
            p.sent_ns == part.sent_ns && p.count == part.count && p.next == part.index
        });
        if !fits {
            self.drop_partial(key);
            return None;
        }
        let p = self.partial.get_mut(&key)?;
        p.bytes.extend_from_slice(part.bytes);
        p.next += 1;
        if p.next == p.count {
            return self.partial.remove(&key).map(|p| p.bytes);
        }
        None
    }

    fn drop_partial(&mut self, key: (u64, usize)) {
        if self.partial.remove(&key).is_some() {
            self.dropped += 1;
        }
    }
}

/// The part index and count of a message's attachment, if it is one part of a split message.
pub fn part_of(attachment: &[u8]) -> Option<(u32, u32)> {
    wire::part_index_of(attachment)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(bytes: &[u8], max: usize) -> Vec<(u32, u32, Vec<u8>)> {
        let all: Vec<&[u8]> = split(bytes, max).collect();
        let n = all.len() as u32;
        all.into_iter()
            .enumerate()
            .map(|(i, b)| (i as u32, n, b.to_vec()))
            .collect()
    }

    fn part(origin: u64, sent_ns: u64, (index, count, bytes): &(u32, u32, Vec<u8>)) -> Part<'_> {
        Part {
            origin,
            sent_ns,
            index: *index,
            count: *count,
            bytes,
        }
    }

    #[test]
    fn a_message_split_in_order_comes_back_whole() {
        let msg: Vec<u8> = (0..10_000u32).map(|i| (i % 251) as u8).collect();
        let p = parts(&msg, 3_000);
        assert_eq!(p.len(), 4);
        assert!(p.iter().all(|(_, _, b)| b.len() <= 3_000));
        let mut r = Reassembly::default();
        let mut out = None;
        for x in &p {
            assert!(out.is_none(), "handed on before the last part");
            out = r.add(1, part(7, 100, x));
        }
        assert_eq!(out.as_deref(), Some(&msg[..]));
        assert_eq!(r.dropped, 0);
    }

    #[test]
    fn a_missing_or_foreign_part_drops_the_message_and_the_next_one_passes() {
        let msg = vec![9u8; 5_000];
        let p = parts(&msg, 2_000);
        let mut r = Reassembly::default();
        // Part 1 lost (a cut link): part 2 does not complete anything.
        assert_eq!(r.add(0, part(7, 100, &p[0])), None);
        assert_eq!(r.add(0, part(7, 100, &p[2])), None);
        assert_eq!(r.dropped, 1);
        // A part of another send time in between: dropped too.
        assert_eq!(r.add(0, part(7, 200, &p[0])), None);
        assert_eq!(r.add(0, part(7, 201, &p[1])), None);
        assert_eq!(r.dropped, 2);
        // The resend, whole, passes; another sender's parts never mix with it.
        let q = parts(&[1u8; 3_000], 2_000);
        assert_eq!(r.add(0, part(7, 400, &p[0])), None);
        assert_eq!(r.add(0, part(8, 300, &q[0])), None);
        assert_eq!(r.add(0, part(7, 400, &p[1])), None);
        assert_eq!(r.add(0, part(8, 300, &q[1])).map(|m| m.len()), Some(3_000));
        assert_eq!(r.add(0, part(7, 400, &p[2])).as_deref(), Some(&msg[..]));
    }

    #[test]
    fn impossible_part_numbers_are_refused() {
        let mut r = Reassembly::default();
        let b = [0u8; 4];
        for (index, count) in [(0, 1), (2, 2), (0, MAX_PARTS + 1)] {
            let p = Part {
                origin: 1,
                sent_ns: 1,
                index,
                count,
                bytes: &b,
            };
            assert_eq!(r.add(0, p), None);
        }
        assert_eq!(split(&[], 10).count(), 0);
        assert_eq!(split(&[1, 2, 3], 10).count(), 1);
    }
}
