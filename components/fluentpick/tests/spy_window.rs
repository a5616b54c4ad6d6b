//! lcm-spy, the reference LCM's monitor, watching a running `fluentpick up`: its window lists
//! every channel of `fluentpick_msgs::channels::ALL` with the type name lcm-spy decoded it as,
//! the rate the node configurations give, and no undecodable message.
//!
//! lcm-spy runs with the type jar of `lcmtypes/spy.sh --build-only` under Xvfb, inside
//! `lcmtypes/spy/SpyTable.java`, which reads the window's channel table back (the cells as the
//! window shows them) and takes a screenshot of the window. Channels nothing publishes while no
//! one teaches (commands on change, episodes, the simulated person)
//! are published by the test at a known rate, with values fluentpick encodes.
//!
//! Multicast stays in a private network namespace. Skipped (printing why) without root, the
//! reference venv (scripts/venv.sh), a JDK or Xvfb, unless FLUENTPICK_REQUIRE_REFERENCE=1.
//! `FLUENTPICK_SPY_SCREENSHOT=docs/images/lcm-spy.png` keeps the screenshot there.

use fluentpick_lcm::Lcm;
use fluentpick_lcm::netns::NetNs;
use fluentpick_msgs::channels::ALL;
use fluentpick_tests::ChildGuard;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

mod support;
use support::{published_rates, silent_channels};

const URL: &str = "udpm://239.255.76.97:7697?ttl=0";
/// Rate of the channels the test publishes itself.
const INJECTED_HZ: f64 = 5.0;
/// Seconds SpyTable waits after the first row before reading (lcm-spy's Hz is the count of the
/// last whole second; its first update after a channel appears is partial), and its readings.
const SETTLE_S: &str = "2.5";
const READINGS: usize = 3;

/// The reference tools: the venv and the directory of lcm.jar and lcm-spy's other jars.
struct Reference {
    venv: PathBuf,
    java_dir: PathBuf,
}

fn missing() -> Option<String> {
    if let Some(why) = NetNs::unavailable_reason() {
        return Some(format!("no network namespace: {why}"));
    }
    for (tool, arg) in [
        ("javac", "-version"),
        ("java", "-version"),
        ("Xvfb", "-help"),
    ] {
        let ok = Command::new(tool)
            .arg(arg)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            return Some(format!("{tool} not found (a JDK and Xvfb are needed)"));
        }
    }
    None
}

fn reference() -> Option<Reference> {
    let venv = std::env::var_os("FLUENTPICK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| fluentpick_tests::workspace_root().join(".venv"));
    let java_dir =
        find(&venv.join("lib"), "lcm.jar").and_then(|j| j.parent().map(Path::to_path_buf));
    let why = match (&java_dir, missing()) {
        (_, Some(why)) => why,
        (None, None) => format!("no lcm.jar in {}: run scripts/venv.sh", venv.display()),
        (Some(_), None) if !venv.join("bin/lcm-gen").exists() => {
            format!("no lcm-gen in {}: run scripts/venv.sh", venv.display())
        }
        (Some(java_dir), None) => {
            return Some(Reference {
                venv,
                java_dir: java_dir.clone(),
            });
        }
    };
    fluentpick_tests::skip("spy_window", &why)
}

fn find(dir: &Path, file: &str) -> Option<PathBuf> {
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let p = e.path();
        if p.is_dir() {
            if let Some(f) = find(&p, file) {
                return Some(f);
            }
        } else if p.file_name().is_some_and(|n| n == file) {
            return Some(p);
        }
    }
    None
}

fn run(cmd: &mut Command) {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// SpyTable's output: the column names and every reading's rows (cells by column name).
fn parse(stdout: &str) -> Vec<Vec<BTreeMap<String, String>>> {
    let mut columns: Vec<String> = Vec::new();
    let mut readings: Vec<Vec<BTreeMap<String, String>>> = Vec::new();
    for line in stdout.lines() {
        let mut f = line.split('\t');
        match f.next() {
            Some("COLUMNS") => columns = f.map(str::to_string).collect(),
            Some("ROW") => {
                let n: usize = f.next().unwrap().parse().unwrap();
                if readings.len() <= n {
                    readings.resize(n + 1, Vec::new());
                }
                let cells: Vec<&str> = f.collect();
                assert_eq!(cells.len(), columns.len(), "{line}");
                readings[n].push(
                    columns
                        .iter()
                        .cloned()
                        .zip(cells.iter().map(|c| c.to_string()))
                        .collect(),
                );
            }
            _ => {}
        }
    }
    readings
}

#[test]
fn lcm_spy_lists_every_channel_with_its_type_its_rate_and_nothing_undecodable() {
    let Some(reference) = reference() else { return };
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();

    // The rates must cover every channel of the table, with or without `up` publishing it.
    let rates = published_rates();
    let silent = silent_channels();
    let mut expected: BTreeMap<&str, f64> = rates.clone();
    for (name, _) in &silent {
        assert!(
            expected.insert(*name, INJECTED_HZ).is_none(),
            "{name} twice"
        );
    }
    let all: BTreeSet<&str> = ALL.iter().map(|c| c.name).collect();
    assert_eq!(
        expected.keys().copied().collect::<BTreeSet<_>>(),
        all,
        "this test's channels are not channels::ALL"
    );

    // The type jar exactly as a user builds it, and the table reader.
    let types_jar = tmp.path().join("fluentpick-types.jar");
    run(
        Command::new(fluentpick_tests::workspace_root().join("lcmtypes/spy.sh"))
            .args(["--build-only", "--jar"])
            .arg(&types_jar)
            .env("FLUENTPICK_VENV", &reference.venv),
    );
    let classes = tmp.path().join("classes");
    let lcm_jar = reference.java_dir.join("lcm.jar");
    run(Command::new("javac")
        .args([
            "-J-XX:TieredStopAtLevel=1",
            "-nowarn",
            "-encoding",
            "UTF-8",
            "-cp",
        ])
        .arg(&lcm_jar)
        .arg("-d")
        .arg(&classes)
        .arg(fluentpick_tests::workspace_root().join("lcmtypes/spy/SpyTable.java")));
    // lcm-spy's classpath as its launcher makes it (lcm.jar and the chart jars beside it), then
    // the types, as CLASSPATH would add them.
    let mut jars: Vec<PathBuf> = std::fs::read_dir(&reference.java_dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.ends_with(".jar") && !n.ends_with("-sources.jar") && n != "lcm.jar"
        })
        .collect();
    jars.sort();
    jars.insert(0, lcm_jar.clone());
    jars.extend([types_jar.clone(), classes.clone()]);
    let classpath = std::env::join_paths(&jars).unwrap();

    let ns = NetNs::create("spywin").unwrap();
    // Xvfb prints its display number once it accepts clients.
    let mut xvfb = ChildGuard::new(
        ns.command("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1024x768x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut display = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(xvfb.stdout().unwrap()),
        &mut display,
    )
    .unwrap();
    let display = format!(":{}", display.trim());
    assert!(display.len() > 1, "Xvfb gave no display");

    let up_log = tmp.path().join("up.log");
    let _up = ChildGuard::new(
        ns.command(env!("CARGO_BIN_EXE_fluentpick"))
            .args(["up", "--lcm-url", URL])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&up_log).unwrap())
            .spawn()
            .unwrap(),
    );

    let stop = Arc::new(AtomicBool::new(false));
    let injector = {
        let bus = ns.run(|| Lcm::new(URL)).unwrap().unwrap();
        let stop = stop.clone();
        std::thread::spawn(move || {
            let period = Duration::from_secs_f64(1.0 / INJECTED_HZ);
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                for (name, data) in &silent {
                    bus.publish_raw(name, data).unwrap();
                }
                next += period;
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            }
        })
    };

    let png = tmp.path().join("lcm-spy.png");
    let spy_out = tmp.path().join("spy.out");
    let spy_err = tmp.path().join("spy.err");
    let mut spy = ChildGuard::new(
        ns.command("java")
            .env("DISPLAY", &display)
            .args([
                "-Djava.net.preferIPv4Stack=true",
                "-Xmx128m",
                "-Xms64m",
                "-cp",
            ])
            .arg(&classpath)
            .args(["SpyTable", SETTLE_S, &READINGS.to_string()])
            .arg(&png)
            .arg(format!("--lcm-url={URL}"))
            .stdout(std::fs::File::create(&spy_out).unwrap())
            .stderr(std::fs::File::create(&spy_err).unwrap())
            .spawn()
            .unwrap(),
    );
    let deadline = Instant::now() + Duration::from_secs(40);
    let status = loop {
        if let Some(s) = spy.try_wait() {
            break Some(s);
        }
        if Instant::now() > deadline {
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    stop.store(true, Ordering::Relaxed);
    injector.join().unwrap();
    let stdout = std::fs::read_to_string(&spy_out).unwrap();
    let stderr = std::fs::read_to_string(&spy_err).unwrap();
    let up_stderr = std::fs::read_to_string(&up_log).unwrap_or_default();
    assert!(
        status.is_some_and(|s| s.success()),
        "SpyTable ({status:?}):\n{stdout}\n{stderr}\nfluentpick up:\n{up_stderr}"
    );

    let readings = parse(&stdout);
    assert_eq!(readings.len(), READINGS, "{stdout}");
    let last = readings.last().unwrap();
    eprintln!("lcm-spy's channel table ({URL}):");
    for row in last {
        eprintln!(
            "  {:<24} {:<20} {:>7} msgs {:>8} Hz  undecodable {}",
            row["Channel"], row["Type"], row["Num Msgs"], row["Hz"], row["Undecodable"]
        );
    }

    let listed: BTreeSet<&str> = last.iter().map(|r| r["Channel"].as_str()).collect();
    assert_eq!(
        listed, all,
        "lcm-spy lists other channels than channels::ALL"
    );
    for info in ALL {
        let rows: Vec<&BTreeMap<String, String>> = readings
            .iter()
            .map(|r| r.iter().find(|row| row["Channel"] == info.name).unwrap())
            .collect();
        let row = rows.last().unwrap();
        // lcm-spy shows the decoding class's simple name ("?? <fingerprint>" when it has none).
        let short = info.type_name.rsplit('.').next().unwrap();
        assert_eq!(row["Type"], short, "{}: {row:?}", info.name);
        assert!(row["Num Msgs"].parse::<u64>().unwrap() > 0, "{row:?}");
        for r in &rows {
            assert_eq!(r["Undecodable"], "0", "{}: {r:?}", info.name);
        }
        // The median of the readings, against the configured rate.
        let mut hz: Vec<f64> = rows.iter().map(|r| r["Hz"].parse().unwrap()).collect();
        hz.sort_by(f64::total_cmp);
        let hz = hz[hz.len() / 2];
        let want = expected[info.name];
        assert!(
            (hz - want).abs() <= (0.15 * want).max(1.5),
            "{}: lcm-spy shows {hz} Hz, expected {want} Hz",
            info.name
        );
    }

    // The screenshot is a PNG of the window (SpyTable sizes it 960x340).
    let image = std::fs::read(&png).unwrap();
    assert_eq!(&image[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let width = u32::from_be_bytes(image[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(image[20..24].try_into().unwrap());
    assert!(width >= 400 && height >= 200, "{width}x{height}");
    if let Some(keep) = std::env::var_os("FLUENTPICK_SPY_SCREENSHOT") {
        std::fs::copy(&png, &keep).unwrap();
        eprintln!(
            "screenshot ({width}x{height}) in {}",
            Path::new(&keep).display()
        );
    }
    eprintln!("took {:.1} s", started.elapsed().as_secs_f64());
}
