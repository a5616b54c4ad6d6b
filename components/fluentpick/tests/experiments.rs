//! `fluentpick experiments --quick`: every built experiment runs, in the shape its report
//! promises, and its teachings are the demo's own flow (same options, same numbers).

use serde_json::Value;
use std::process::Command;

fn fluentpick(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fluentpick"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_quick_experiments_run_every_built_experiment_and_match_the_demo() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("experiments");
    let out = fluentpick(&[
        "experiments",
        "--quick",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["reps"], 2);
    assert_eq!(r["executions"], 3);
    assert_eq!(r["E1"]["teachings"]["teachings"], 2);
    assert_eq!(r["E1"]["runs"].as_array().unwrap().len(), 2);
    let objects = r["E3"]["objects"].as_array().unwrap();
    let names: Vec<&str> = objects.iter().map(|o| o[0].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "rigid 250 g",
            "rigid 900 g",
            "flexible 100 g",
            "small deformable 250 g"
        ]
    );
    // The source policies adapted to the three other objects, two teachings each.
    let adapted = r["E3"]["adapted"].as_array().unwrap();
    let names: Vec<&str> = adapted.iter().map(|o| o[0].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["rigid 900 g", "flexible 100 g", "small deformable 250 g"]
    );
    for a in adapted {
        assert_eq!(a[1]["teachings"], 2, "{a}");
        // No demonstration of their own: the source's time sets the targets.
        assert_eq!(
            a[1]["demo_s"]["mean"], objects[0][1]["demo_s"]["mean"],
            "{a}"
        );
    }
    // Two delays, anticipation off and on.
    let cells = r["E6"]["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    assert_eq!(
        cells.iter().filter(|c| c[1] == true).count(),
        2,
        "{cells:?}"
    );
    assert_eq!(r["H"]["scenarios"].as_array().unwrap().len(), 2);
    // E1b: a policy with and one without the stabilising term, each executed 3 times from the
    // taught start and 3 times from moved starts, with their distance to the demonstration.
    let variants = r["E1b"]["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 2);
    assert_eq!(variants[0]["stabilize"], true);
    assert_eq!(variants[1]["stabilize"], false);
    assert_eq!(
        variants[0]["teaching"]["rounds"],
        r["E1"]["runs"][0]["rounds"]
    );
    for v in variants {
        for k in ["unperturbed", "perturbed"] {
            assert_eq!(v[k]["executions"], 3, "{v}");
            let ade = v[k]["ade_m"].as_f64().unwrap();
            assert!(ade > 0.0 && ade < 0.5, "{k}: {ade}");
        }
    }
    // E5: two simulated participants, each in T1 and T2, teaching within the time budget.
    let trials = r["E5"]["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 2);
    for (t, name) in trials.iter().zip(["T1", "T2"]) {
        assert_eq!(t["name"], name);
        assert_eq!(t["teachings"]["teachings"], 2, "{t}");
        assert!(t["successes"].as_u64().unwrap() <= 2);
        // No round starts after the budget; the last one may run to the execution timeout
        // (30 s), with the robot's way home and the object's reset before it.
        let training = t["teachings"]["training_s"]["max"].as_f64().unwrap();
        assert!(
            training < r["E5"]["budget_s"].as_f64().unwrap() + 30.0 + 10.0,
            "{t}"
        );
    }
    // E2: a demonstration each, then corrections for the object moved across it, per variant.
    let variants = r["E2"]["variants"].as_array().unwrap();
    let names: Vec<&str> = variants.iter().map(|v| v[0].as_str().unwrap()).collect();
    assert_eq!(names, ["DMP", "V1", "V2"]);
    for v in variants {
        assert_eq!(v[1]["teachings"], 2, "{v}");
        assert!(
            v[1]["rounds"]["mean"].as_f64().unwrap() >= 1.0,
            "corrected: {v}"
        );
        // Hands-off executions were timed (within the attractor's 30 s timeout), against the
        // demonstration's time.
        let t = &v[1];
        assert_eq!(t["executions"], 6, "{v}");
        let exec = t["execution_s"]["mean"].as_f64().unwrap();
        assert!(exec > 0.0 && exec <= 31.0, "{v}");
        let speedup = v[2]["mean"].as_f64().unwrap();
        assert!(speedup > 0.0 && speedup.is_finite(), "{v}");
        assert!(t["feedback_s"]["mean"].as_f64().unwrap() > 0.0, "{v}");
    }
    // The DMP teachings ran in the DMP style, theirs the demonstration of their own.
    let dmp_runs: Vec<&str> = r["E2"]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["label"].as_str().unwrap())
        .filter(|l| l.contains("DMP"))
        .collect();
    assert_eq!(
        dmp_runs,
        [
            "E2/demonstration-DMP/seed-1",
            "E2/demonstration-DMP/seed-2",
            "E2/DMP-moved/seed-1",
            "E2/DMP-moved/seed-2"
        ]
    );
    // E4: the taught policies (E1's first teaching, run once) executed at 3 new positions.
    let e4 = &r["E4"];
    assert_eq!(e4["taught"]["rounds"], r["E1"]["runs"][0]["rounds"]);
    assert_eq!(e4["positions"].as_array().unwrap().len(), 3);
    // Each a success alone, after the person guided the arm back, or a failure.
    let e4_counts = ["successes", "after_guidance", "failures"].map(|k| e4[k].as_u64().unwrap());
    assert_eq!(e4_counts.iter().sum::<u64>(), 3, "{e4_counts:?}");
    for run in e4["runs"].as_array().unwrap() {
        assert_eq!(run["executions"], 1, "{run}");
        assert_eq!(run["rounds"], 0, "no teaching: {run}");
    }
    assert_eq!(r["H"]["runs"].as_array().unwrap().len(), 2);
    for t in [&r["E1"]["teachings"], &r["H"]["teachings"]] {
        assert_eq!(t["executions"], t["teachings"].as_u64().unwrap() * 3, "{t}");
    }
    // A teaching two experiments share ran once and reports the same.
    let e1 = &r["E1"]["runs"][0];
    let e3 = &r["E3"]["runs"][0];
    for k in ["rounds", "training_s", "execution_s", "success"] {
        assert_eq!(e1[k], e3[k], "{k}");
    }

    // E1's first teaching is `fluentpick demo` with the same seed and executions.
    let demo_dir = tmp.path().join("demo");
    let demo = fluentpick(&[
        "demo",
        "--seed",
        "1",
        "--executions",
        "3",
        "--json",
        "--out",
        demo_dir.to_str().unwrap(),
    ]);
    assert!(demo.status.success());
    let d: Value = serde_json::from_slice(&demo.stdout).unwrap();
    assert_eq!(e1["label"], "E1/grocery/seed-1");
    assert_eq!(e1["rounds"], d["rounds"]);
    assert_eq!(e1["training_s"], d["training_time_s"]);
    assert_eq!(e1["execution_s"], d["exec_time_s"]);
    assert_eq!(e1["success"], d["success_rate"]);

    // The report beside the paper.
    let md = std::fs::read_to_string(out_dir.join("REPORT.md")).unwrap();
    for needle in [
        "## E1: Table I",
        "| paper, 5 teachings (real robot) | 10.94 (10.1–11.7)",
        "## E3: Table II",
        "(Table II, *adp*;",
        "## E6:",
        "## E4: new positions",
        "| paper, 20 positions | 13 | 3 | 4 |",
        "## H: held out",
        "## E1b: the ablation",
        "| paper, without | | | 45 % | 0.051 | 50 % | 0.090 |",
        "## E5: Table III",
        "## E2: the baseline comparison",
        "| 48 s, 2.67 s, 3.71× |",
        "| 197 s, 8.43 s, 1.17× |",
    ] {
        assert!(md.contains(needle), "REPORT.md lacks {needle:?}:\n{md}");
    }
    // Fig. 2 by aspect, in the report and as a picture: three bars a round.
    assert!(
        md.contains("| round | total [s] | attractor [s] | γ [s] | gripper [s] |"),
        "{md}"
    );
    let by_aspect = r["E1"]["feedback_per_round_by_aspect_s"]
        .as_array()
        .unwrap();
    assert!(!by_aspect.is_empty());
    let gamma: f64 = by_aspect.iter().map(|a| a[1].as_f64().unwrap_or(0.0)).sum();
    assert!(gamma > 0.0, "the teacher pressed γ: {by_aspect:?}");
    let fig2 = std::fs::read_to_string(out_dir.join("fig2_corrections.svg")).unwrap();
    // The background, three bars a round, three legend swatches.
    assert_eq!(
        fig2.matches("<rect").count(),
        1 + 3 * by_aspect.len() + 3,
        "{fig2}"
    );
    // The first teaching's paths: the demonstration, its first and last rounds named.
    let rounds = std::fs::read_to_string(out_dir.join("e1_rounds.svg")).unwrap();
    let last = r["E1"]["runs"][0]["rounds"].as_u64().unwrap();
    for name in [
        "demonstrated".to_string(),
        "round 1".to_string(),
        format!("round {last}"),
    ] {
        assert!(rounds.contains(&name), "{name} in {rounds}");
    }
    // Fig. 3: each frame's field after the demonstration and after the corrections.
    for (frame, file) in [("object", "fig3_object.svg"), ("goal", "fig3_goal.svg")] {
        let fig3 = std::fs::read_to_string(out_dir.join(file)).unwrap();
        for panel in ["after the demonstration", "after the corrections"] {
            assert!(
                fig3.contains(&format!("{frame} frame: {panel}")),
                "{file}: {panel}"
            );
        }
    }
    let e4 = std::fs::read_to_string(out_dir.join("e4_positions.svg")).unwrap();
    let positions = r["E4"]["positions"].as_array().unwrap().len();
    // A dot a position, and the taught one.
    assert_eq!(e4.matches("<circle").count(), positions + 1, "{e4}");
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(json["E1"]["runs"], r["E1"]["runs"]);
    // The runs' logs are not kept by default, but for the teachings whose demonstration
    // E1b's executions are measured against.
    let runs = out_dir.join("runs");
    assert!(!runs.join("E1/grocery/seed-2/demo.lcmlog").exists());
    assert!(!runs.join("E3/flexible-100-g/seed-1/demo.lcmlog").exists());
    assert!(runs.join("E1/grocery/seed-1/demo.lcmlog").exists());
    assert!(runs.join("E1b/without-um/seed-1/demo.lcmlog").exists());
}

#[test]
fn an_unknown_experiment_is_refused_by_name() {
    let out = fluentpick(&["experiments", "--only", "E1,E7"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("E7: no such experiment"), "{err}");
}
