//! Event logs written by fluentpick are read by the reference `lcm.EventLog` with every event
//! equal, and the reverse.

use fluentpick_lcm::log::{LogEvent, LogReader, LogWriter};
use fluentpick_tests::{Venv, payload, run_python};

fn events() -> Vec<LogEvent> {
    let sizes = [0usize, 1, 7, 200, 65_536, 300_001];
    sizes
        .iter()
        .enumerate()
        .map(|(i, &n)| LogEvent {
            event_number: i as i64,
            timestamp: 1_700_000_000_000_000 + i as i64 * 1234,
            channel: if i == 5 {
                "X".repeat(999)
            } else {
                format!("CHAN_{i}")
            },
            data: payload(i as u64, n),
        })
        .collect()
}

/// Prints every event of a log as `eventnum timestamp channel datahex`, one per line.
const PY_DUMP: &str = "
import lcm, sys
for e in lcm.EventLog(sys.argv[1], 'r'):
    print(e.eventnum, e.timestamp, e.channel, e.data.hex())
";

#[test]
fn reference_reads_fluentpick_log() {
    const T: &str = "reference_reads_fluentpick_log";
    let Some(venv) = Venv::find(T) else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fp.lcm");
    let evs = events();
    let mut w = LogWriter::create(&path).unwrap();
    for e in &evs {
        w.write(e.timestamp, &e.channel, &e.data).unwrap();
    }
    w.sync().unwrap();
    drop(w);
    let out = run_python(&venv, None, PY_DUMP, &[path.to_str().unwrap()]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), evs.len());
    for (line, e) in lines.iter().zip(&evs) {
        let expected = format!(
            "{} {} {} {}",
            e.event_number,
            e.timestamp,
            e.channel,
            e.data
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect::<String>()
        );
        assert!(*line == expected, "event {} differs", e.event_number);
    }
}

#[test]
fn fluentpick_reads_reference_log() {
    const T: &str = "fluentpick_reads_reference_log";
    let Some(venv) = Venv::find(T) else { return };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ref.lcm");
    let evs = events();
    // Hand the reference the events as hex on stdin-free argv: one file per event is overkill,
    // so pass them through a small text file.
    let spec = dir.path().join("events.txt");
    let text: String = evs
        .iter()
        .map(|e| {
            let hex: String = e.data.iter().map(|b| format!("{b:02x}")).collect();
            format!("{} {} {}\n", e.timestamp, e.channel, hex)
        })
        .collect();
    std::fs::write(&spec, text).unwrap();
    let script = "
import lcm, sys
log = lcm.EventLog(sys.argv[1], 'w', overwrite=True)
for line in open(sys.argv[2]):
    ts, ch, hexdata = (line.rstrip('\\n').split(' ') + [''])[:3]
    log.write_event(int(ts), ch, bytes.fromhex(hexdata))
log.close()
";
    run_python(
        &venv,
        None,
        script,
        &[path.to_str().unwrap(), spec.to_str().unwrap()],
    );
    let mut r = LogReader::open(&path).unwrap();
    let mut got = vec![];
    while let Some(e) = r.next_event().unwrap() {
        got.push(e);
    }
    assert!(r.damage().is_empty(), "{:?}", r.damage());
    assert_eq!(got.len(), evs.len());
    for (g, e) in got.iter().zip(&evs) {
        assert!(g == e, "event {} differs", e.event_number);
    }
}
