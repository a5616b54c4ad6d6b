//! The other objects of the paper's Table II, taught from scratch by the scripted teacher: the
//! behaviours that only they need (a gentler approach learned from a knocked-over object, a heavy
//! object carried and set down on the shelf) end to end.

use fluentpick_demo::flow::{DemoOptions, Summary, run_demo};
use fluentpick_sim::Scenario;

fn teach(file: &str, seed: u64) -> Summary {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config/scenarios")
        .join(file);
    let scenario = Scenario::from_file(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut opts = DemoOptions::new(scenario, dir.path());
    opts.seed = Some(seed);
    let s = run_demo(&opts, |_| {})
        .expect("the teaching flow finishes")
        .summary;
    eprintln!("{file} seed {seed}: {s:?}");
    s
}

#[test]
fn a_small_deformable_object_knocked_over_is_then_approached_gently() {
    // Its topple speed (0.15 m/s) is under the teacher's first contact speed (0.25 m/s): until
    // the teacher learned from the topples, every execution of this seed knocked it over.
    let s = teach("table2-small-deformable-250g.toml", 3);
    assert!(s.success_rate >= 0.9, "success {}", s.success_rate);
    assert!(s.exec_time_s <= 3.1, "execution {} s", s.exec_time_s);
}

#[test]
fn a_heavy_bottle_is_carried_to_the_shelf_and_set_down_there() {
    // 900 g sags the compliant arm 2 cm; the demonstrating person lifts by it, the board takes
    // the weight and the person presses open there.
    let s = teach("table2-rigid-900g.toml", 2);
    assert!(s.success_rate >= 0.9, "success {}", s.success_rate);
    assert!(s.exec_time_s <= 3.5, "execution {} s", s.exec_time_s);
}
