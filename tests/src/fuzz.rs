//! The fuzz targets' bodies: each takes arbitrary bytes and must neither panic nor allocate
//! without a bound. `fuzz/` (cargo-fuzz, nightly) drives them with libFuzzer; the stable test
//! `tests/tests/fuzz_corpus.rs` replays the checked-in corpus through the same functions, so
//! every input found once stays a regression test.

use fluentpick_lcm::log::{LogReader, LogRecord};
use fluentpick_lcm::udpm::reassembly::{Limits, Reassembler};
use fluentpick_lcm::udpm::wire::{self, Datagram};
use fluentpick_system::{Configs, NodeKind};

/// A target's body.
pub type Target = fn(&[u8]);

/// The targets, by the name of their corpus directory.
pub const TARGETS: &[(&str, Target)] = &[
    ("datagrams", datagrams),
    ("messages", messages),
    ("log", log),
    ("lcm_files", lcm_files),
    ("configs", configs),
    ("policy", policy),
    ("pad_script", pad_script),
];

/// A stream of udpm datagrams (each prefixed by a 2-byte length) from four senders, through
/// the parser and the reassembler, within its memory bound.
pub fn datagrams(data: &[u8]) {
    let limits = Limits {
        max_total_bytes: 1 << 20,
        max_buffers: 16,
        max_message_size: 1 << 20,
    };
    let mut r: Reassembler<u8> = Reassembler::new(limits);
    let mut rest = data;
    while rest.len() >= 3 {
        let sender = rest[0] % 4;
        let len = usize::from(u16::from_be_bytes([rest[1], rest[2]])).min(rest.len() - 3);
        let (dgram, tail) = rest[3..].split_at(len);
        rest = tail;
        if let Ok(Datagram::Fragment { header, body }) = wire::parse(dgram) {
            let _ = r.accept(&sender, &header, body);
            assert!(r.memory_bytes() <= limits.max_total_bytes + wire::MAX_DATAGRAM);
        }
    }
}

/// Every registered message type decoding the bytes (also behind its own fingerprint).
pub fn messages(data: &[u8]) {
    for t in fluentpick_msgs::registry::all_types() {
        let _ = (t.decode_json)(data);
        let mut framed = t.fingerprint.to_be_bytes().to_vec();
        framed.extend_from_slice(data);
        let _ = (t.decode_json)(&framed);
    }
}

/// An LCM event log, read to the end (damage is skipped and counted, never a panic).
pub fn log(data: &[u8]) {
    let Ok(mut r) = LogReader::new(std::io::Cursor::new(data)) else {
        return;
    };
    while let Ok(Some(rec)) = r.next_record() {
        if let LogRecord::Event(e) = rec {
            assert!(e.data.len() <= data.len());
        }
    }
}

/// A `.lcm` type definition file.
pub fn lcm_files(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = lcm_codegen::parse_str(text, std::path::Path::new("fuzz.lcm"));
    }
}

/// Every node's configuration, a scenario and a gamepad mapping, from the same TOML text.
pub fn configs(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut c = Configs::default();
    for kind in [
        NodeKind::FrankaShim,
        NodeKind::FrameSwitcher,
        NodeKind::Attractor,
        NodeKind::GripperScheduler,
        NodeKind::JoystickTeacher,
    ] {
        let _ = c.set_from_toml(kind, text, "fuzz.toml");
    }
    let _ = fluentpick_sim::Scenario::from_toml_str(text, "fuzz.toml");
    let _ = fluentpick_teacher::mapping::Mapping::from_toml_str(text, "fuzz.toml");
}

/// A policy file (JSON): loaded only if every value is in range.
pub fn policy(data: &[u8]) {
    let _ = fluentpick_policy::muds::MudsPolicy::from_json(data, std::path::Path::new("fuzz.json"));
}

/// A scripted gamepad session, as CSV and as TOML.
pub fn pad_script(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = fluentpick_teacher::script::parse_script(text, "fuzz.csv");
        let _ = fluentpick_teacher::script::parse_script(text, "fuzz.toml");
    }
}
