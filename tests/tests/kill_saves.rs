//! Policies survive a SIGKILL at any moment of a save: a child process saves corrected policy
//! sets back to back; it is killed at random points, and every time the directory loads whole
//! (every frame, all from one save: the last, or the one before it when the last was cut off).

use fluentpick_attractor::store::{load_policies, save_policies};
use fluentpick_demo::flow::{DemoOptions, run_demo};
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Set in the child: the directory to save into, again and again.
const CHILD_DIR: &str = "FLUENTPICK_SAVE_LOOP_DIR";

/// The child's loop (a no-op test in the parent's run).
#[test]
fn save_loop_child() {
    let Some(dir) = std::env::var_os(CHILD_DIR).map(PathBuf::from) else {
        return;
    };
    let base = load_policies(&dir.join("base")).expect("the base policies");
    let live = dir.join("live");
    let mut set = base.clone();
    for i in 0u64.. {
        // A correction every round, as a teaching session makes them: each save differs.
        for p in set.values_mut() {
            p.correct_gamma(DVec3::new(0.45, -0.3, 0.2), if i % 2 == 0 { 1 } else { -1 });
        }
        save_policies(&live, &set).expect("a save");
    }
}

fn frames(dir: &Path) -> Vec<String> {
    load_policies(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .keys()
        .cloned()
        .collect()
}

#[test]
fn policies_load_whole_after_a_kill_at_any_point_of_a_save() {
    if std::env::var_os(CHILD_DIR).is_some() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Base policies from a short teaching (the demonstration and one round).
    let mut opts = DemoOptions::new(fluentpick_sim::Scenario::grocery(), dir.path().join("demo"));
    opts.max_rounds = 1;
    opts.autonomous_runs = 0;
    let report = run_demo(&opts, |_| {}).unwrap();
    let base = dir.path().join("base");
    std::fs::create_dir_all(&base).unwrap();
    save_policies(&base, &load_policies(&report.policy_dir).unwrap()).unwrap();
    let want = frames(&base);
    assert!(!want.is_empty());

    let live = dir.path().join("live");
    let mut rng: u64 = 0x2545_f491_4f6c_dd1d;
    let mut delays = Vec::new();
    for _ in 0..12 {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "save_loop_child",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_DIR, dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Once a first save exists, kill at a random point 5–200 ms later.
        let deadline = Instant::now() + Duration::from_secs(20);
        while !live.join("policies.set.json").exists() {
            assert!(Instant::now() < deadline, "the child never saved");
            std::thread::sleep(Duration::from_millis(2));
        }
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let delay = Duration::from_micros(5_000 + rng % 195_000);
        std::thread::sleep(delay);
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        delays.push(delay);
        assert_eq!(frames(&live), want, "after a kill {delay:?} into the saves");
    }
    assert_eq!(delays.len(), 12);
}
