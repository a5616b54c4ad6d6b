//! Property tests of the pure fragment reassembler: any order, duplicates and losses, and a
//! flood of hostile fragments that must stay within the memory bounds.

use fluentpick_lcm::udpm::reassembly::{Limits, Outcome, Reassembler};
use fluentpick_lcm::udpm::wire::{Datagram, FragmentHeader, encode_fragments, parse};
use proptest::prelude::*;

fn feed(r: &mut Reassembler<u8>, sender: u8, dgram: &[u8]) -> Option<(String, Vec<u8>)> {
    match parse(dgram) {
        Ok(Datagram::Fragment { header, body }) => match r.accept(&sender, &header, body) {
            Outcome::Complete { channel, data } => Some((channel, data)),
            _ => None,
        },
        _ => None,
    }
}

/// A message to fragment: (sender, seqno, channel, data, fragment size).
fn message() -> impl Strategy<Value = (u8, u32, String, Vec<u8>, usize)> {
    (
        0u8..3,
        0u32..4,
        "[A-Z]{1,8}",
        prop::collection::vec(any::<u8>(), 1..6000),
        40usize..2000,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Every message whose fragments all arrive (in any order, some twice) comes out exactly
    /// once and intact; one with a fragment lost never comes out.
    #[test]
    fn reorder_duplicate_loss(
        msgs in prop::collection::vec(message(), 1..5),
        shuffle_seed in any::<u64>(),
        dup_mask in any::<u64>(),
        lose in prop::collection::vec(any::<bool>(), 5),
    ) {
        // unique keys: a (sender, seqno) pair is one message
        let mut seen = std::collections::HashSet::new();
        let msgs: Vec<_> = msgs.into_iter().filter(|m| seen.insert((m.0, m.1))).collect();
        let mut dgrams = vec![];
        let mut expected = vec![];
        for (i, (sender, seq, ch, data, fsize)) in msgs.iter().enumerate() {
            let frags = encode_fragments(*seq, ch, data, *fsize).unwrap();
            let lost = lose[i] && frags.len() > 1;
            for (j, f) in frags.iter().enumerate() {
                if lost && j == frags.len() / 2 {
                    continue;
                }
                dgrams.push((*sender, f.clone()));
                if dup_mask >> (dgrams.len() % 64) & 1 == 1 {
                    dgrams.push((*sender, f.clone()));
                }
            }
            if !lost {
                expected.push((ch.clone(), data.clone()));
            }
        }
        // Fisher-Yates with a xorshift stream
        let mut x = shuffle_seed | 1;
        for i in (1..dgrams.len()).rev() {
            x ^= x << 13; x ^= x >> 7; x ^= x << 17;
            dgrams.swap(i, (x % (i as u64 + 1)) as usize);
        }
        let mut r = Reassembler::new(Limits::default());
        let mut got: Vec<_> = dgrams.iter().filter_map(|(s, d)| feed(&mut r, *s, d)).collect();
        got.sort();
        expected.sort();
        prop_assert!(got == expected, "got {} messages, expected {}", got.len(), expected.len());
    }

    /// Random headers and bodies (sizes up to 2^32, any offsets, counts and numbers) never
    /// make the store exceed its byte or buffer bounds, and a valid message sent afterwards
    /// still arrives.
    #[test]
    fn hostile_fragments_stay_bounded(
        frags in prop::collection::vec(
            (any::<u8>(), 0u32..64, any::<u32>(), any::<u32>(), any::<u16>(), any::<u16>(), 0usize..3000),
            1..400,
        ),
        small_sizes in any::<bool>(),
    ) {
        let limits = Limits { max_total_bytes: 256 * 1024, max_buffers: 50, max_message_size: 1 << 28 };
        let mut r = Reassembler::new(limits);
        for (sender, seqno, size, off, no, n, len) in frags {
            let (size, off, no, n) = if small_sizes {
                // plausible-looking lies: sizes and offsets near each other
                (size % 20_000, off % 20_000, no % 8, n % 8)
            } else {
                (size, off, no, n)
            };
            let h = FragmentHeader { seqno, msg_size: size, fragment_offset: off, fragment_no: no, fragments_in_msg: n };
            let mut body = vec![b'c'; len];
            if no == 0 && len > 2 { body[1] = 0; }
            let _ = r.accept(&sender, &h, &body);
            prop_assert!(r.partial_count() <= limits.max_buffers);
            // one message alone may exceed the byte cap, but only by what it really received
            prop_assert!(r.memory_bytes() <= limits.max_total_bytes + 20_000 + 4096,
                "memory {}", r.memory_bytes());
        }
        let data: Vec<u8> = (0..50_000u32).map(|i| i as u8).collect();
        let mut out = None;
        for f in encode_fragments(99, "OK", &data, 1400).unwrap() {
            out = out.or(feed(&mut r, 200, &f));
        }
        prop_assert!(out == Some(("OK".to_string(), data)));
    }
}

#[test]
fn a_flood_of_huge_claims_allocates_nothing_big() {
    // 10,000 fragments each claiming a 256 MiB message: memory stays at what actually arrived.
    let mut r: Reassembler<u32> = Reassembler::new(Limits::default());
    for i in 0..10_000u32 {
        let h = FragmentHeader {
            seqno: i,
            msg_size: 1 << 28,
            fragment_offset: (i % 4000) * 65_000,
            fragment_no: 1 + (i % 4000) as u16,
            fragments_in_msg: 4100,
        };
        assert_eq!(r.accept(&(i % 7), &h, &[0u8; 1000]), Outcome::Pending);
        assert!(r.partial_count() <= 1000);
        assert!(r.memory_bytes() <= 16 << 20);
    }
    assert!(r.counters().evicted >= 9000);
}
