//! REPORT.md: every table beside the paper's figures, with the seed, the command and the wall
//! time, and what the simulation cannot say.

use crate::tables::Report;
use crate::teachings::Teachings;
use fluentpick_demo::picks::PickTiming;
use std::fmt::Write;

/// The paper's Table I (5 teachings on the real robot): max, mean, min.
/// The paper's execution-time goal, s.
const TARGET_EXECUTION_S: f64 = 3.0;
/// A close command sent this soon (s) after an execution started went as early as it could.
const PROMPT_CLOSE_S: f64 = 0.1;
/// Fingers that held this soon (s) after they started closed on an object already between
/// them (the simulated hand's travel onto one takes 0.15-0.2 s).
const FINGER_TRAVEL_S: f64 = 0.3;

/// Where the time of executions slower than the paper's 3 s went, from the log: when the close
/// went out, when the fingers started (the gripper's delay after it) and held, and how long the
/// carry and retreat took after the grasp. When the close went out promptly and the fingers
/// held as they came, the grasp waited for nothing but the gripper, and the note says so.
/// `None` for executions fast enough, or when the log cannot say.
fn over_target(t: &PickTiming, execution_s: f64) -> Option<String> {
    let known = [t.close_command_s, t.delay_s, t.grasp_s, t.after_grasp_s]
        .iter()
        .all(|x| x.is_finite());
    if !(known && execution_s > TARGET_EXECUTION_S) {
        return None;
    }
    let started = t.close_command_s + t.delay_s;
    let times = format!(
        "close sent at {:.2} s, the fingers started at {started:.2} s and held at {:.2} s, \
         then {:.2} s of carrying and retreat",
        t.close_command_s, t.grasp_s, t.after_grasp_s
    );
    let waited_for_the_gripper =
        t.close_command_s <= PROMPT_CLOSE_S && t.grasp_s - started <= FINGER_TRAVEL_S;
    Some(if waited_for_the_gripper {
        format!(
            "the grasp waited only for the gripper's {:.2} s delay: {times}",
            t.delay_s
        )
    } else {
        times
    })
}

const TABLE1: [(&str, [f64; 3]); 5] = [
    ("demo [s]", [11.70, 10.94, 10.10]),
    ("feedback [s]", [10.324, 6.796, 4.560]),
    ("total time [s]", [165.44, 97.47, 66.61]),
    ("rounds", [17.0, 10.4, 6.0]),
    ("success [%]", [100.0, 82.0, 50.0]),
];

/// The paper's Table III, per trial: (demo time, training time, rounds, execution time) as
/// (max, mean, min), and its successes of 10.
const TABLE3: [(&str, [[f64; 3]; 4], usize); 2] = [
    (
        "T1",
        [
            [34.10, 13.04, 6.40],
            [600.0, 323.30, 129.0],
            [36.0, 19.40, 6.0],
            [4.97, 3.42, 2.17],
        ],
        9,
    ),
    (
        "T2",
        [
            [14.90, 8.63, 3.90],
            [285.0, 121.22, 0.0],
            [23.0, 9.11, 0.0],
            [4.00, 2.81, 2.07],
        ],
        9,
    ),
];

/// The paper's E2 (Sec. V-B), one teaching each: training time [s], final execution [s],
/// speed-up over the demonstration.
const E2_PAPER: [(&str, [f64; 3]); 3] = [
    ("DMP", [197.0, 8.43, 1.17]),
    ("V1", [48.0, 2.67, 3.71]),
    ("V2", [46.0, 2.24, 4.41]),
];

/// The paper's Table II, adapting the source policy: correction time [s], rounds, success [%]
/// for the 900 g, flexible and small deformable objects.
const TABLE2_ADAPTED: [(f64, f64, f64); 3] =
    [(0.0, 0.0, 98.0), (38.0, 4.0, 100.0), (24.0, 4.0, 96.0)];

/// The paper's Table II, new demonstrations: correction time [s], rounds, success [%].
const TABLE2_NEW: [(f64, f64, f64); 4] = [
    (51.0, 5.0, 88.0),
    (46.0, 5.0, 96.0),
    (59.0, 7.0, 98.0),
    (73.0, 8.0, 98.0),
];

fn row(t: &Teachings) -> [String; 6] {
    [
        t.demo_s.text(2),
        t.feedback_s.text(2),
        t.training_s.text(1),
        t.rounds.text(1),
        t.execution_s.text(2),
        t.success_text(),
    ]
}

fn limits(t: &Teachings) -> String {
    let notes: Vec<String> = [
        (t.started_over, "started over"),
        (t.round_limit, "at the round limit"),
        (t.unfinished, "unfinished"),
    ]
    .into_iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} {what}"))
    .collect();
    if notes.is_empty() {
        String::new()
    } else {
        format!(" ({})", notes.join(", "))
    }
}

/// Table II's rows: each object's teachings beside the paper's (correction time, rounds,
/// success).
fn table2_rows(m: &mut String, objects: &[(String, Teachings)], paper: &[(f64, f64, f64)]) {
    for ((name, t), (ct, rounds, success)) in objects.iter().zip(paper) {
        let _ = writeln!(
            m,
            "| {name}{} | {} | {} | {} | {} | {} | {ct} s, {rounds}, {success} % |",
            limits(t),
            t.rounds.text(1),
            t.training_s.text(1),
            t.feedback_s.text(2),
            t.execution_s.text(2),
            t.success_text()
        );
    }
}

/// The report in Markdown; `command` is how it was made.
pub fn markdown(r: &Report, command: &str) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# The paper's experiments in simulation\n");
    let _ = writeln!(
        m,
        "Command: `{command}` (seed {}, {} teachings per set-up, {} autonomous executions each, \
         at most {} rounds{}). Wall time {:.0} s on this machine.\n",
        r.seed,
        r.reps,
        r.executions,
        r.max_rounds,
        if r.quick { ", quick" } else { "" },
        r.wall_s
    );
    let _ = writeln!(
        m,
        "Each teaching is a whole `fluentpick demo` flow in lockstep: the scripted teacher \
         (`components/demo/src/person.rs`) demonstrates, corrects and judges through the bus \
         only. The columns are the demo's (docs/RESULTS.md): *total time* runs from the start of \
         the demonstration to the end of the last teaching round; *execution* is the mean of the \
         autonomous executions; each cell is mean (min–max) over the teachings.\n"
    );
    let header = "| | demo [s] | feedback [s] | total time [s] | rounds | execution [s] | success |\n|---|---:|---:|---:|---:|---:|---:|";

    if let Some(e1) = &r.e1 {
        let _ = writeln!(m, "## E1: Table I, the grocery set-up\n\n{header}");
        let c = row(&e1.teachings);
        let _ = writeln!(
            m,
            "| fluentpick, {} teachings{} | {} |",
            e1.teachings.teachings,
            limits(&e1.teachings),
            c.join(" | ")
        );
        let p: Vec<String> = TABLE1
            .iter()
            .map(|(_, [max, mean, min])| format!("{mean} ({min}–{max})"))
            .collect();
        let _ = writeln!(
            m,
            "| paper, 5 teachings (real robot) | {} | {} | {} | {} | ≤ 3 | {} % |\n",
            p[0], p[1], p[2], p[3], p[4]
        );
        let _ = writeln!(
            m,
            "Fig. 2, correction time per round (`fig2_corrections.svg`; the mean over the \
             teachings that had the round; the split by aspect is the teacher's own count of \
             the 10 ms pad messages carrying each correction, the total the attractor's):\n\n\
             | round | total [s] | attractor [s] | γ [s] | gripper [s] |\n|---:|---:|---:|---:|---:|"
        );
        for (k, (total, by)) in e1
            .feedback_per_round_s
            .iter()
            .zip(&e1.feedback_per_round_by_aspect_s)
            .enumerate()
        {
            let _ = writeln!(
                m,
                "| {} | {total:.2} | {:.2} | {:.2} | {:.2} |",
                k + 1,
                by[0],
                by[1],
                by[2]
            );
        }
        let _ = writeln!(
            m,
            "\nThe first teaching's end-effector paths, round by round over its demonstration \
             (`e1_rounds.svg`).\n\nFig. 3, the first teaching's attractor fields (x_des − x, top \
             view) after the demonstration, with its path, and after the corrections, with the \
             last execution's: the object frame's (`fig3_object.svg`) and the goal frame's \
             (`fig3_goal.svg`).\n"
        );
    }
    if let Some(e1b) = &r.e1b {
        let _ = writeln!(
            m,
            "## E1b: the ablation of the uncertainty-minimising term\n\nOne teaching with the \
             policy's stabilising term −α∇σ² and one without (the same seed), each then executed \
             hands-off from the taught start and from starts moved {:.0} cm round it; the \
             average distance error (ADE) is each executed path's mean distance to the \
             demonstrated one.\n\n| policy | rounds | total time [s] | success | ADE [m] | \
             success, perturbed | ADE, perturbed [m] |\n|---|---:|---:|---:|---:|---:|---:|",
            100.0 * crate::plan::E1B_PERTURBATION_M
        );
        let share = |e: &crate::tables::Executions| {
            if e.executions == 0 {
                "–".to_string()
            } else {
                format!(
                    "{} of {} ({:.0} %)",
                    e.successes,
                    e.executions,
                    100.0 * e.successes as f64 / e.executions as f64
                )
            }
        };
        for v in &e1b.variants {
            let _ = writeln!(
                m,
                "| {} | {} | {:.1} | {} | {:.3} | {} | {:.3} |",
                if v.stabilize { "with" } else { "without" },
                v.teaching.rounds,
                v.teaching.training_s,
                share(&v.unperturbed),
                v.unperturbed.ade_m,
                share(&v.perturbed),
                v.perturbed.ade_m
            );
        }
        let _ = writeln!(
            m,
            "| paper, with | | | 95 % | 0.023 | 100 % | 0.034 |\n\
             | paper, without | | | 45 % | 0.051 | 50 % | 0.090 |\n\n\
             The paper does not give its perturbation's size; 5 cm is this report's choice.\n"
        );
    }
    if let Some(e2) = &r.e2 {
        let _ = writeln!(
            m,
            "## E2: the baseline comparison, the object moved across the demonstration\n\n\
             One demonstration of the grocery pick (no teaching), then the object moved {:.0} cm \
             across the approach and the object frame left where it was demonstrated, so the \
             motion itself must be reshaped to the object, and sped up, with corrections: the \
             DMP baseline with τ adaptation (position from a DMP per frame, the stick's ε on its \
             attractor, a corrected round teaching it the corrected path; orientation and \
             gripper from the MUDS policies), MUDS with γ and the bounded attractor (V1), and \
             with the attractor alone (V2). The speed-up is over the demonstration.\n\n\
             | variant | rounds | training [s] | execution [s] | speed-up | success | paper: \
             training [s], execution [s], speed-up |\n\
             |---|---:|---:|---:|---:|---:|---|",
            100.0 * crate::plan::E2_SHIFT_M
        );
        for (variant, t, speedup) in &e2.variants {
            let paper = E2_PAPER
                .iter()
                .find(|(v, _)| v == variant)
                .map_or(String::new(), |(_, [a, b, c])| {
                    format!("{a:.0} s, {b:.2} s, {c:.2}×")
                });
            let _ = writeln!(
                m,
                "| {variant}, {} teachings{} | {} | {} | {} | {} | {} | {paper} |",
                t.teachings,
                limits(t),
                t.rounds.text(1),
                t.training_s.text(1),
                t.execution_s.text(2),
                speedup.text(2),
                t.success_text()
            );
        }
        let _ = writeln!(
            m,
            "\nExecution time and speed-up are over every execution, failures included (a grasp \
             on air ends an execution early, an execution the DMP drags out ends at the 30 s \
             timeout). The paper gives one teaching per variant on the real robot.\n"
        );
    }
    if let Some(e3) = &r.e3 {
        let _ = writeln!(
            m,
            "## E3: Table II, four objects, a new demonstration each\n\n| object | rounds | \
             total time [s] | feedback [s] | execution [s] | success | paper (new): correction \
             time [s], rounds, success |\n|---|---:|---:|---:|---:|---:|---|"
        );
        table2_rows(&mut m, &e3.objects, &TABLE2_NEW);
        let _ = writeln!(
            m,
            "\nAdapting the source object's policies (the 250 g bottle's teaching of the same \
             seed) to each object with corrections alone, no new demonstration (Table II, \
             *adp*; the targets are the source demonstration's):\n\n| object | rounds | total \
             time [s] | feedback [s] | execution [s] | success | paper (adp): correction time \
             [s], rounds, success |\n|---|---:|---:|---:|---:|---:|---|"
        );
        table2_rows(&mut m, &e3.adapted, &TABLE2_ADAPTED);
        let _ = writeln!(
            m,
            "\nThe paper does not define its correction time beyond the table; it is given beside \
             the total time, which for an adaptation starts at its first round.\n"
        );
    }
    if let Some(e4) = &r.e4 {
        let n = e4.positions.len();
        let _ = writeln!(
            m,
            "## E4: new positions, the policies taught once\n\nThe grocery policies of one \
             teaching ({}, {} rounds) executed hands-off once with the object moved from where \
             it was taught, drawn in the paper's ranges (x −0.26…0.02 m, y −0.30…0.28 m; z is \
             not varied: the simulated table has nothing to stand the object on). The frame \
             switcher follows the tracked object, so the object policy moves with it.\n\n\
             | | successes alone | after guidance back | failures |\n|---|---:|---:|---:|\n\
             | fluentpick, {n} positions | {} | {} | {} |\n\
             | paper, 20 positions | 13 | 3 | 4 |\n",
            e4.taught.label, e4.taught.rounds, e4.successes, e4.after_guidance, e4.failures
        );
        let _ = writeln!(
            m,
            "The positions by outcome: `e4_positions.svg`.\n\n\
             | offset x [m] | offset y [m] | outcome |\n|---:|---:|---|"
        );
        for (d, outcome) in &e4.positions {
            let _ = writeln!(m, "| {:+.3} | {:+.3} | {outcome} |", d[0], d[1]);
        }
        let _ = writeln!(
            m,
            "\nAs the paper's teacher did, the simulated person guides a robot that stopped for \
             uncertainty before the pick back by hand, toward where their demonstration came \
             down before moving in (relative to the object), and lets go once the policy is \
             certain again; the execution then goes on hands-off.\n"
        );
    }
    if let Some(e5) = &r.e5 {
        let _ = writeln!(
            m,
            "## E5: Table III, a simulated user study\n\n{} teacher models that differ as people \
             do (`fluentpick_experiments::teachers`: demonstration speed, how quickly they press \
             again, how hard they push the stick, how early they close, how fast they let the \
             hand meet the object, how soon they react once a round is under way, how much their \
             hand shakes the stick, and which trial they prefer), each in T1 (γ with the bounded attractor, a comfortable \
             demonstration) and T2 (a demonstration {}× faster, the attractor unbounded, no γ), \
             teaching for at most {:.0} simulated seconds; a trial succeeds when its final \
             execution puts the object in the goal in at most {} s.\n\n| trial | demo [s] | \
             training [s] | rounds | execution [s] | successes | preferred by (their successes) \
             |\n|---|---:|---:|---:|---:|---:|---:|",
            e5.participants,
            crate::teachers::FAST_DEMO,
            e5.budget_s,
            crate::tables::STUDY_TARGET_S
        );
        for t in &e5.trials {
            let x = &t.teachings;
            let _ = writeln!(
                m,
                "| {}, fluentpick{} | {} | {} | {} | {} | {} of {} | {} ({}) |",
                t.name,
                limits(x),
                x.demo_s.text(2),
                x.training_s.text(1),
                x.rounds.text(1),
                x.execution_s.text(2),
                t.successes,
                x.teachings,
                t.preferred_by,
                t.successes_preferring
            );
        }
        for (name, cols, successes) in TABLE3 {
            let c: Vec<String> = cols
                .iter()
                .map(|[max, mean, min]| format!("{mean} ({min}–{max})"))
                .collect();
            let _ = writeln!(
                m,
                "| {name}, paper (10 people) | {} | {} | {} | {} | {successes} of 10 | no clear \
                 preference |",
                c[0], c[1], c[2], c[3]
            );
        }
        let _ = writeln!(
            m,
            "\nEach simulated person's hand shakes the stick by their own amount (a tremor smooth \
             over the teacher model's `stick_tremor_s`, up to {} of full deflection beyond its \
             `stick_noise`, {} in the trial they do not prefer). The paper found clear personal \
             preferences between the trials and, as a group, none; what a preference costs it \
             did not measure. Here a person in the trial they do not prefer presses again {}× \
             more slowly and shakes {}× more: the model's assumption, not a measured figure. Fatigue is not \
             modelled. In T2, where γ does \
             nothing (the status line shows the unbounded style), the teacher model corrects \
             speed with the stick instead: toward where the hand should go next while the motion \
             heads there (pushed along a motion headed elsewhere, the field would be taught to \
             run off), and against the motion to slow it.\n",
            crate::teachers::MAX_STICK_NOISE,
            crate::teachers::MAX_STICK_NOISE * crate::teachers::ILL_AT_EASE,
            crate::teachers::ILL_AT_EASE,
            crate::teachers::ILL_AT_EASE
        );
    }
    if let Some(e6) = &r.e6 {
        let _ = writeln!(
            m,
            "## E6: the gripper scheduler's anticipation, under the paper's delay and others\n\n\
             | gripper delay | anticipation | rounds | execution [s] | success | on the move |\n\
             |---|---|---:|---:|---:|---:|"
        );
        for (delay, on, t) in &e6.cells {
            let _ = writeln!(
                m,
                "| {delay} | {}{} | {} | {} | {} | {} of {} |",
                if *on { "on" } else { "off" },
                limits(t),
                t.rounds.text(1),
                t.execution_s.text(2),
                t.success_text(),
                t.on_the_move,
                t.executions
            );
        }
        let _ = writeln!(m, "\nBeyond the paper: it has no anticipation.\n");
    }
    if let Some(h) = &r.held_out {
        let range = &h.range;
        let _ = writeln!(
            m,
            "## H: held out, scenarios the teacher was never tuned on\n\n{} scenarios drawn from \
             seed {} (`fluentpick_experiments::scenarios::held_out`): the object and the goal's \
             shelf anywhere within the arm's reach on the table ({:.1}–{:.1} m from its base, up \
             to {:.0}° either side), the start {} from the object on any side (the \
             demonstrating hand turns the fingers across the way in), {} above the table, an object of Table II's sizes and \
             masses, one of three delay distributions. One teaching each; each run's \
             `scenario.toml` runs it again with `fluentpick demo --scenario`. The teacher's \
             corrections were developed on other sets (`--held-out-seed 1000001` among them); \
             this one is kept out of that.\n\n{header}",
            h.scenarios.len(),
            h.seed,
            range.reach_m[0],
            range.reach_m[1],
            range.bearing_rad.to_degrees(),
            cm_range(range.start_distance_m),
            cm_range(range.start_height_m),
        );
        let _ = writeln!(
            m,
            "| held out{} | {} |",
            limits(&h.teachings),
            row(&h.teachings).join(" | ")
        );
        if let Some(e1) = &r.e1 {
            let _ = writeln!(
                m,
                "| shipped grocery (E1) | {} |",
                row(&e1.teachings).join(" | ")
            );
        }
        let _ = writeln!(
            m,
            "\nWhere the held-out teachings' rounds went, per teaching: {} (a hands-off round is \
             one of the trials the person runs before ending the teaching).",
            h.teachings.rounds_by_kind_text()
        );
        let _ = writeln!(
            m,
            "\n| scenario | rounds | execution [s] | success | note |\n|---|---:|---:|---:|---|"
        );
        for (d, run) in h.scenarios.iter().zip(&h.runs) {
            let outcomes: Vec<String> = run
                .outcomes
                .iter()
                .filter(|(k, _)| *k != "success")
                .map(|(k, v)| format!("{v} {k}"))
                .collect();
            let mut notes = outcomes;
            if run.started_over() {
                notes.insert(
                    0,
                    format!(
                        "{} demonstrations (started over at the round limit)",
                        run.demonstrations
                    ),
                );
            }
            notes.extend(run.missed.text());
            notes.extend(over_target(&run.timing, run.execution_s));
            let note = run.error.clone().unwrap_or_else(|| notes.join("; "));
            let _ = writeln!(
                m,
                "| {d} | {} | {:.2} | {:.0} % | {note} |",
                run.rounds,
                run.execution_s,
                100.0 * run.success
            );
        }
        let _ = writeln!(
            m,
            "\nGoal: every teaching ≥ 95 % successful: {} ({} of {} scenarios short of it; {} \
             of those lost only grasps whose fingers started closing sooner than any that held, \
             the gripper's delay drawn shorter than the hand takes to reach the object: the \
             policy closes as the motion starts). For executions over {TARGET_EXECUTION_S:.0} s the note gives, from the run's log, where \
             their time went (means over the hands-off executions), and says when the grasp \
             waited for nothing but the gripper's delay.\n",
            if h.off_target.is_empty() {
                "met"
            } else {
                "not met"
            },
            h.off_target.len(),
            h.scenarios.len(),
            h.off_target_by_short_delays
        );
    }
    let _ = writeln!(
        m,
        "## Not measured\n\nWhat the simulation cannot say is left out rather than invented: \
         a person's comfort and workload, a real gripper's unreliability beyond its delay \
         distribution."
    );
    m
}

/// `[lo, hi]` m as "20 cm" or "0–60 cm".
fn cm_range([lo, hi]: [f64; 2]) -> String {
    if lo < hi {
        format!("{:.0}–{:.0} cm", lo * 100.0, hi * 100.0)
    } else {
        format!("{:.0} cm", lo * 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SLOW_GRIPPER: PickTiming = PickTiming {
        close_command_s: 0.02,
        delay_s: 1.7,
        grasp_s: 1.9,
        after_grasp_s: 1.5,
    };

    #[test]
    fn the_table_says_how_many_started_over_gave_up_or_did_not_finish() {
        let mut t = Teachings::of(&[], 25);
        assert_eq!(limits(&t), "");
        t.started_over = 2;
        t.round_limit = 1;
        assert_eq!(limits(&t), " (2 started over, 1 at the round limit)");
        t.started_over = 0;
        t.unfinished = 3;
        assert_eq!(limits(&t), " (1 at the round limit, 3 unfinished)");
    }

    #[test]
    fn a_prompt_close_held_as_the_fingers_came_waited_only_for_the_gripper() {
        let why = over_target(&SLOW_GRIPPER, 3.4).expect("a note");
        assert!(
            why.starts_with("the grasp waited only for the gripper's 1.70 s delay"),
            "{why}"
        );
        assert!(
            why.contains("held at 1.90 s") && why.contains("1.50 s of carrying"),
            "{why}"
        );
    }

    #[test]
    fn a_late_close_is_told_without_blaming_the_gripper_and_fast_runs_get_no_note() {
        let late = PickTiming {
            close_command_s: 0.6,
            grasp_s: 2.5,
            ..SLOW_GRIPPER
        };
        let why = over_target(&late, 4.0).expect("a note");
        assert!(why.starts_with("close sent at 0.60 s"), "{why}");
        assert_eq!(over_target(&SLOW_GRIPPER, 2.9), None);
        assert_eq!(over_target(&PickTiming::UNKNOWN, 3.4), None);
    }
}
