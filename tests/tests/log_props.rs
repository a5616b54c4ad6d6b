//! Property tests of the event-log reader on truncated and bit-flipped files: every event whose
//! bytes are intact, before and after the damage, is recovered; damage is reported.

use fluentpick_lcm::log::{LogEvent, LogReader, LogWriter};
use proptest::prelude::*;
use std::io::Cursor;

fn events() -> impl Strategy<Value = Vec<LogEvent>> {
    prop::collection::vec(
        ("[A-Z_]{1,12}", prop::collection::vec(any::<u8>(), 0..300)),
        2..12,
    )
    .prop_map(|v| {
        v.into_iter()
            .enumerate()
            .map(|(i, (channel, data))| LogEvent {
                event_number: i as i64,
                timestamp: 1_600_000_000_000_000 + 10 * i as i64,
                channel,
                data,
            })
            .collect()
    })
}

fn write(events: &[LogEvent]) -> (Vec<u8>, Vec<std::ops::Range<usize>>) {
    let mut w = LogWriter::new(Vec::new());
    let mut ranges = vec![];
    for e in events {
        let start = w.get_ref().len();
        w.write_event(e).unwrap();
        ranges.push(start..w.get_ref().len());
    }
    (w.into_inner(), ranges)
}

fn read(bytes: Vec<u8>) -> (Vec<LogEvent>, usize) {
    let mut r = LogReader::new(Cursor::new(bytes)).unwrap();
    let mut out = vec![];
    while let Some(e) = r.next_event().unwrap() {
        out.push(e);
    }
    (out, r.damage().len())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn truncation_keeps_every_complete_event(evs in events(), cut in any::<prop::sample::Index>()) {
        let (bytes, ranges) = write(&evs);
        let len = cut.index(bytes.len());
        let complete: Vec<_> = evs.iter().zip(&ranges).filter(|(_, r)| r.end <= len).map(|(e, _)| e.clone()).collect();
        let partial = ranges.iter().any(|r| r.start < len && r.end > len);
        let (got, damage) = read(bytes[..len].to_vec());
        prop_assert!(got == complete, "got {} events, expected {}", got.len(), complete.len());
        prop_assert_eq!(damage > 0, partial);
    }

    #[test]
    fn bit_flips_lose_only_the_damaged_event(
        evs in events(),
        flips in prop::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..3),
    ) {
        let (mut bytes, ranges) = write(&evs);
        let mut hit = vec![false; evs.len()];
        for (at, bit) in &flips {
            let i = at.index(bytes.len());
            bytes[i] ^= 1 << bit;
            hit[ranges.iter().position(|r| r.contains(&i)).unwrap()] = true;
        }
        let (got, _) = read(bytes);
        // every untouched event comes back, in order; touched ones may be missing or altered
        let mut it = got.iter();
        for (e, h) in evs.iter().zip(&hit) {
            if *h {
                continue;
            }
            prop_assert!(it.any(|g| g == e), "intact event {} lost", e.event_number);
        }
        let extra = got.len() as i64 - hit.iter().filter(|h| !**h).count() as i64;
        prop_assert!(extra <= hit.iter().filter(|h| **h).count() as i64);
    }
}
