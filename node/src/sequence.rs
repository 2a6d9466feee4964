//! rmw_zenoh's sequence numbers: every sample a publisher puts carries
//! its sequence number and GID in the attachment
//! ([`crate::rmw_zenoh::attachment`]), rising by one per sample. A sample
//! whose number does not rise past the last one seen from its publisher
//! is a replay (or a duplicate) and is dropped, as is a sample without an
//! attachment (rmw_zenoh drops those too). The publishers remembered per
//! topic are bounded: a GID past [`MAX_PUBLISHERS`] is dropped as well.

use std::collections::HashMap;

/// The most publishers remembered per topic (a topic has one or a few; a
/// flood of forged GIDs must not grow the node's memory).
pub const MAX_PUBLISHERS: usize = 64;

/// Why a sample was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dropped {
    /// Its sequence number does not rise past its publisher's last.
    Replayed,
    /// No attachment, or one that is not rmw_zenoh's.
    Unattached,
    /// A new publisher past [`MAX_PUBLISHERS`].
    TooManyPublishers,
}

/// The last sequence number seen per publisher GID on one topic.
#[derive(Debug, Clone, Default)]
pub struct Sequences {
    last: HashMap<[u8; 16], i64>,
}

impl Sequences {
    /// Checks the sample's attachment fields (`None`: none, or not
    /// rmw_zenoh's) and remembers its number when it is taken.
    pub fn check(&mut self, attachment: Option<(i64, [u8; 16])>) -> Result<(), Dropped> {
        let Some((seq, gid)) = attachment else {
            return Err(Dropped::Unattached);
        };
        let full = self.last.len() >= MAX_PUBLISHERS;
        match self.last.get_mut(&gid) {
            Some(last) if seq <= *last => Err(Dropped::Replayed),
            Some(last) => {
                *last = seq;
                Ok(())
            }
            None if full => Err(Dropped::TooManyPublishers),
            None => {
                self.last.insert(gid, seq);
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_that_does_not_rise_is_dropped_per_publisher() {
        let mut s = Sequences::default();
        let (a, b) = ([1u8; 16], [2u8; 16]);
        assert_eq!(s.check(Some((1, a))), Ok(()));
        assert_eq!(s.check(Some((2, a))), Ok(()));
        // a replay, a duplicate: dropped
        assert_eq!(s.check(Some((1, a))), Err(Dropped::Replayed));
        assert_eq!(s.check(Some((2, a))), Err(Dropped::Replayed));
        // another publisher has its own numbers; gaps are allowed
        assert_eq!(s.check(Some((1, b))), Ok(()));
        assert_eq!(s.check(Some((7, a))), Ok(()));
        assert_eq!(s.check(None), Err(Dropped::Unattached));
        // bounded: a flood of new GIDs past the cap is dropped
        for k in 0..MAX_PUBLISHERS as u8 {
            let _ = s.check(Some((1, [k + 10; 16])));
        }
        assert_eq!(
            s.check(Some((1, [250; 16]))),
            Err(Dropped::TooManyPublishers)
        );
        assert_eq!(s.check(Some((8, a))), Ok(()));
    }
}
