//! The generator's phases, driven through the pure core with synthetic robot states.

mod dmp;
mod executing;
mod inputs;
mod timing;
mod training;

use super::*;
use fluentpick_msgs::fluentpick::{
    ActiveFrame, Episode, FrankaCommand, FrankaState, MudsStatus, Teleop,
};

fn cfg() -> AttractorConfig {
    let mut c = AttractorConfig::default();
    c.muds.restarts = 2; // keep the fit quick; the optimiser is tested in the policy core
    c.autosave = false;
    c
}

fn state(us: i64, p: DVec3, v: DVec3) -> FrankaState {
    FrankaState {
        utime: us,
        position: p.to_array(),
        orientation: [0.0, 1.0, 0.0, 0.0], // pointing down
        linear_velocity: v.to_array(),
        ..Default::default()
    }
}

/// One step with the robot resting at `p` and these TELEOP messages.
fn step_at_rest(core: &mut AttractorCore, us: i64, p: DVec3, teleop: &[Teleop]) -> Outputs {
    core.step(
        us,
        Inputs {
            state: Some(&state(us, p, DVec3::ZERO)),
            teleop,
            ..Default::default()
        },
    )
}

struct Teacher {
    seq: i32,
}

impl Teacher {
    fn say(&mut self, us: i64, command: i8) -> Teleop {
        self.seq += 1;
        Teleop {
            utime: us,
            connected: true,
            deadman: true,
            command,
            command_sequence: self.seq,
            ..Default::default()
        }
    }
    fn hold(&self, us: i64) -> Teleop {
        Teleop {
            utime: us,
            connected: true,
            deadman: true,
            command_sequence: self.seq,
            ..Default::default()
        }
    }
}

const START: DVec3 = DVec3::new(0.4, 0.0, 0.3);
const END: DVec3 = DVec3::new(0.6, 0.1, 0.3);

/// Records a 4 s straight demonstration at 100 Hz and trains; returns the core and the time.
fn trained() -> (AttractorCore, Teacher, i64) {
    trained_with(cfg())
}

fn trained_with(c: AttractorConfig) -> (AttractorCore, Teacher, i64) {
    let (mut core, t, us, training, job) = recorded_with(c);
    let out = core.step(us, Inputs::training(job.run()));
    assert_eq!(core.phase(), Phase::Idle);
    let ep = &out.episodes[0];
    assert_eq!(
        ep.points, training.points,
        "the status announced the points"
    );
    assert_eq!(ep.kind, Episode::KIND_DEMONSTRATION);
    assert!(
        (ep.duration_s - 4.0).abs() < 0.1,
        "demo duration {}",
        ep.duration_s
    );
    assert!(ep.points >= 30, "{} points", ep.points);
    (core, t, us)
}

/// Records the demonstration of [`trained`] and stops: the core asks for the fit. Returns the
/// Training status and the fit too.
fn recorded() -> (AttractorCore, Teacher, i64, MudsStatus, TrainingJob) {
    recorded_with(cfg())
}

fn recorded_with(c: AttractorConfig) -> (AttractorCore, Teacher, i64, MudsStatus, TrainingJob) {
    let mut core = AttractorCore::new(c);
    let mut t = Teacher { seq: 0 };
    let mut us = 0;
    let rec = t.say(us, Teleop::CMD_RECORD_START);
    step_at_rest(&mut core, us, START, &[rec]);
    assert_eq!(core.phase(), Phase::Recording);
    for i in 1..=400 {
        us = i * 10_000;
        let s = i as f64 / 400.0;
        let p = START.lerp(END, s);
        let out = core.step(
            us,
            Inputs {
                state: Some(&state(us, p, (END - START) / 4.0)),
                teleop: &[t.hold(us)],
                ..Default::default()
            },
        );
        let cmd = out.command.expect("a command every 10 ms");
        assert_eq!(cmd.kind, FrankaCommand::KIND_COMPLIANT);
    }
    us += 10_000;
    let stop = t.say(us, Teleop::CMD_RECORD_STOP);
    let out = step_at_rest(&mut core, us, END, &[stop]);
    // The stop reports Training (with the points to fit) before the fit runs.
    assert_eq!(core.phase(), Phase::Training);
    assert!(out.episodes.is_empty(), "no fit yet");
    let training = out.status.expect("a status as training starts");
    assert_eq!(training.phase, MudsStatus::PHASE_TRAINING);
    let job = out.training.expect("the fit is asked for");
    assert!(core.training_in_flight());
    (core, t, us, training, job)
}

/// 10 ms on, presses "execute" with the robot resting at `at`.
fn execute_from(core: &mut AttractorCore, t: &mut Teacher, us: &mut i64, at: DVec3) {
    *us += 10_000;
    let go = t.say(*us, Teleop::CMD_EXECUTE);
    step_at_rest(core, *us, at, &[go]);
}
