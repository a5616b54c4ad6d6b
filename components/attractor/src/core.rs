//! The attractor generator as a pure state machine: `step(now, inputs) -> outputs`, no I/O, no
//! clock. Alg. 1 of the paper: record a demonstration, train one MUDS policy per frame, execute at
//! 100 Hz while the teacher holds the dead-man, spreading every correction into the policy.

use crate::config::{AttractorConfig, CorrectionStyle};
use crate::frame::{FramePose, quat_from_wxyz, quat_to_wxyz};
use crate::glue::{FramePolicy, Query};
use crate::recorder::{DemoRecorder, RecordedTick};
use crate::training::{TrainingJob, TrainingOutcome};
use fluentpick_lcm::Schedule;
use fluentpick_msgs::fluentpick::{
    ActiveFrame, Episode, FrankaCommand, FrankaState, GripperTarget, MudsStatus, Teleop,
};
use glam::{DQuat, DVec3};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Idle,
    Recording,
    Training,
    Executing,
    GoingToStart,
}

impl Phase {
    pub fn to_lcm(self) -> i8 {
        match self {
            Phase::Idle => MudsStatus::PHASE_IDLE,
            Phase::Recording => MudsStatus::PHASE_RECORDING,
            Phase::Training => MudsStatus::PHASE_TRAINING,
            Phase::Executing => MudsStatus::PHASE_EXECUTING,
            Phase::GoingToStart => MudsStatus::PHASE_GOING_TO_START,
        }
    }
}

/// What arrived since the last tick. Only the newest state and frame matter; every TELEOP
/// message counts (edge-triggered commands and discrete steps).
#[derive(Debug, Default)]
pub struct Inputs<'a> {
    pub state: Option<&'a FrankaState>,
    pub frame: Option<&'a ActiveFrame>,
    pub teleop: &'a [Teleop],
    /// The result of the fit the core asked for in [`Outputs::training`], once it is done.
    pub training: Option<TrainingOutcome>,
}

impl Inputs<'_> {
    /// Only a finished fit.
    pub fn training(outcome: TrainingOutcome) -> Self {
        Self {
            training: Some(outcome),
            ..Self::default()
        }
    }
}

/// Something the node must do outside the pure core.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    /// Save every policy (after each round when autosave is on, and on CMD_SAVE).
    Save,
    /// Replace the policies with the saved ones (CMD_LOAD).
    Load,
}

#[derive(Debug, Default)]
pub struct Outputs {
    pub command: Option<FrankaCommand>,
    pub gripper_target: Option<GripperTarget>,
    pub status: Option<MudsStatus>,
    pub episodes: Vec<Episode>,
    pub requests: Vec<Request>,
    /// A stopped recording's fit, to run outside the step (it takes up to seconds). The core
    /// reports Training and holds the robot until its outcome comes back in
    /// [`Inputs::training`]; who runs it, and where, is the node's choice.
    pub training: Option<TrainingJob>,
}

/// Why an input was not used; each is counted in MUDS_STATUS.dropped_inputs and logged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    NonFiniteState,
    BadFrame,
    CommandOutOfPhase,
    NoPolicy,
    /// A TELEOP no newer than the last one: a duplicate, or overtaken by a newer one.
    StaleTeleop,
    /// A TELEOP from a second teacher while the first is still sending.
    SecondTeacher,
}

struct Execution {
    start_utime: i64,
    /// Time (µs) during which the teacher corrected, measured on the injected clock.
    feedback_us: i64,
    corrected: bool,
}

/// The `dmp` style: the DMP of the frame being executed, started when the execution started or
/// when its frame became active.
struct DmpRun {
    frame: String,
    start_us: i64,
    /// The tick the DMP last stepped at.
    last_us: i64,
    /// The attractor commanded since the start (seconds since it, frame coordinates) while
    /// the phase was within the learned motion: the corrected path the DMP learns.
    path: Vec<(f64, DVec3)>,
    /// The phase and the stick's offset ε at the last point of `path`.
    phase: f64,
    eps: DVec3,
    /// The stick corrected the attractor in this part.
    corrected: bool,
}

/// A DMP part longer than this (10 min at 100 Hz) stops recording its path.
const MAX_DMP_PATH: usize = 60_000;

/// A recording that has stopped and waits for its fit.
struct PendingFit {
    stop_utime: i64,
    /// Resampled points about to be fitted, over every frame (MUDS_STATUS.points meanwhile).
    points: i32,
}

pub struct AttractorCore {
    cfg: AttractorConfig,
    phase: Phase,
    style: CorrectionStyle,
    recorder: DemoRecorder,
    policies: BTreeMap<String, FramePolicy>,
    start_pose: Option<(DVec3, DQuat)>,
    /// The frame the last taught point belongs to: execution ends there.
    final_frame: Option<String>,
    state: Option<FrankaState>,
    frame: ActiveFrame,
    last_teleop: Option<Teleop>,
    last_teleop_utime: i64,
    /// When the last valid FRANKA_STATE arrived, and whether it has gone stale since.
    state_seen_us: Option<i64>,
    robot_lost: bool,
    last_command_sequence: Option<i32>,
    taught_width: f64,
    execution: Option<Execution>,
    recording_start_utime: i64,
    round: i32,
    dropped: i32,
    saves: i32,
    save_failures: i32,
    last_drop: Option<DropReason>,
    command_schedule: Schedule,
    status_schedule: Schedule,
    /// When the last command tick ran: the span a correction seen at a tick stood for.
    last_tick_us: Option<i64>,
    /// The fit asked for that has not come back.
    fit_in_flight: Option<PendingFit>,
    last_query: Option<Query>,
    /// Discrete steps received since the last tick: every TELEOP message with a step is one.
    pending_gamma_steps: i32,
    /// The pose held while idle, latched when the generator became idle.
    hold_pose: Option<(DVec3, DQuat)>,
    /// An ACTIVE_FRAME has arrived (until then the frame is "world", provisionally).
    frame_heard: bool,
    pending_gripper_steps: i32,
    dmp_run: Option<DmpRun>,
}

impl std::fmt::Debug for AttractorCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AttractorCore")
            .field("phase", &self.phase)
            .field("frames", &self.policies.keys().collect::<Vec<_>>())
            .field("round", &self.round)
            .finish_non_exhaustive()
    }
}

fn world_frame() -> ActiveFrame {
    ActiveFrame {
        frame: "world".into(),
        orientation: [1.0, 0.0, 0.0, 0.0],
        reason: "no frame switcher heard yet".into(),
        ..Default::default()
    }
}

impl AttractorCore {
    pub fn new(cfg: AttractorConfig) -> Self {
        let style = cfg.correction_style;
        let taught_width = cfg.open_width;
        let command_schedule = Schedule::new(cfg.command_rate_hz);
        let status_schedule = Schedule::new(cfg.status_rate_hz);
        Self {
            cfg,
            phase: Phase::Idle,
            style,
            recorder: DemoRecorder::new(),
            policies: BTreeMap::new(),
            start_pose: None,
            final_frame: None,
            state: None,
            frame: world_frame(),
            last_teleop: None,
            last_teleop_utime: i64::MIN,
            state_seen_us: None,
            robot_lost: false,
            last_command_sequence: None,
            taught_width,
            execution: None,
            recording_start_utime: 0,
            round: 0,
            dropped: 0,
            saves: 0,
            save_failures: 0,
            last_drop: None,
            command_schedule,
            status_schedule,
            last_tick_us: None,
            fit_in_flight: None,
            last_query: None,
            pending_gamma_steps: 0,
            hold_pose: None,
            frame_heard: false,
            pending_gripper_steps: 0,
            dmp_run: None,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn round(&self) -> i32 {
        self.round
    }

    pub fn style(&self) -> CorrectionStyle {
        self.style
    }

    /// The `dmp` style while executing: the running DMP's frame, τ and nominal τ.
    pub fn dmp_tau(&self) -> Option<(&str, f64, f64)> {
        let run = self.dmp_run.as_ref()?;
        let dmp = self.policies.get(&run.frame)?.dmp()?;
        Some((run.frame.as_str(), dmp.tau(), dmp.nominal_tau()))
    }

    /// The node reports how a requested save went; MUDS_STATUS counts both outcomes, so a
    /// teacher sees a failing disk before the teaching is lost.
    pub fn note_save(&mut self, saved: bool) {
        if saved {
            self.saves = self.saves.saturating_add(1);
        } else {
            self.save_failures = self.save_failures.saturating_add(1);
        }
    }

    pub fn dropped_inputs(&self) -> i32 {
        self.dropped
    }

    pub fn last_drop(&self) -> Option<DropReason> {
        self.last_drop
    }

    pub fn policies(&self) -> &BTreeMap<String, FramePolicy> {
        &self.policies
    }

    pub fn config(&self) -> &AttractorConfig {
        &self.cfg
    }

    /// Replaces the policies (after a load); the start pose and final frame come with them.
    pub fn install_policies(&mut self, policies: BTreeMap<String, FramePolicy>) {
        self.final_frame = policies
            .values()
            .max_by(|a, b| a.taught_end_time().total_cmp(&b.taught_end_time()))
            .map(|p| p.frame().to_string());
        self.start_pose = policies
            .values()
            .min_by(|a, b| a.taught_start_time().total_cmp(&b.taught_start_time()))
            .map(|p| p.recording_start());
        self.policies = policies;
    }

    fn drop_input(&mut self, why: DropReason) {
        self.dropped = self.dropped.saturating_add(1);
        self.last_drop = Some(why);
        tracing::debug!(?why, total = self.dropped, "attractor: input dropped");
    }

    /// One tick. Call at any rate ≥ the command rate; commands go out at `command_rate_hz`.
    pub fn step(&mut self, now_us: i64, inputs: Inputs<'_>) -> Outputs {
        let mut out = Outputs::default();
        if let Some(outcome) = inputs.training {
            self.apply_training(now_us, outcome, &mut out);
        }
        if let Some(state) = inputs.state {
            let finite = state
                .position
                .iter()
                .chain(&state.orientation)
                .all(|v| v.is_finite());
            if finite && quat_from_wxyz(state.orientation).is_some() {
                self.state = Some(state.clone());
                self.state_seen_us = Some(now_us);
            } else {
                self.drop_input(DropReason::NonFiniteState);
            }
        }
        if let Some(frame) = inputs.frame {
            if FramePose::from_lcm(frame.position, frame.orientation).is_some() {
                self.frame = frame.clone();
                self.frame_heard = true;
            } else {
                self.drop_input(DropReason::BadFrame);
            }
        }
        for t in inputs.teleop {
            // A duplicated or overtaken message would step γ or the gripper a second time, or
            // bring back an older correction; its command is known by its sequence anyway.
            if self
                .last_teleop
                .as_ref()
                .is_some_and(|l| t.utime <= l.utime)
            {
                self.drop_input(DropReason::StaleTeleop);
                continue;
            }
            self.last_teleop = Some(t.clone());
            self.last_teleop_utime = now_us;
            if t.connected && t.deadman {
                self.pending_gamma_steps += i32::from(t.gamma_step.signum());
                self.pending_gripper_steps += i32::from(t.gripper_step.signum());
            }
            self.handle_command(now_us, t, &mut out);
        }
        if !self.command_schedule.due(now_us) {
            return out;
        }
        self.tick(now_us, &mut out);
        self.last_tick_us = Some(now_us);
        if self.status_schedule.due(now_us) {
            out.status = Some(self.status(now_us));
        }
        out
    }

    fn deadman_held(&self, now_us: i64) -> bool {
        let fresh = now_us.saturating_sub(self.last_teleop_utime)
            <= (self.cfg.teleop_timeout_s * 1e6) as i64;
        fresh
            && self
                .last_teleop
                .as_ref()
                .is_some_and(|t| t.connected && t.deadman)
    }

    fn handle_command(&mut self, now_us: i64, t: &Teleop, out: &mut Outputs) {
        if self.last_command_sequence == Some(t.command_sequence) {
            return;
        }
        self.last_command_sequence = Some(t.command_sequence);
        let recording = self.phase == Phase::Recording;
        // While a fit runs, nothing may replace the recording or the policies it will install:
        // those commands are dropped (counted) until it is back.
        let settled = !recording && !matches!(self.phase, Phase::Executing | Phase::Training);
        match t.command {
            Teleop::CMD_NONE => {}
            Teleop::CMD_RECORD_START if settled => {
                self.recorder = DemoRecorder::new();
                self.taught_width = self.cfg.open_width;
                self.recording_start_utime = now_us;
                self.phase = Phase::Recording;
                tracing::info!("attractor: recording a demonstration");
            }
            Teleop::CMD_RECORD_STOP if recording => self.finish_recording(now_us, out),
            Teleop::CMD_EXECUTE
                if self.phase == Phase::Idle || self.phase == Phase::GoingToStart =>
            {
                if self.policies.contains_key(&self.frame.frame) {
                    self.phase = Phase::Executing;
                    self.execution = Some(Execution {
                        start_utime: now_us,
                        feedback_us: 0,
                        corrected: false,
                    });
                    tracing::info!(frame = %self.frame.frame, round = self.round + 1, "attractor: executing");
                } else {
                    self.drop_input(DropReason::NoPolicy);
                    tracing::warn!(frame = %self.frame.frame, "attractor: no policy for the active frame");
                }
            }
            Teleop::CMD_STOP => match self.phase {
                Phase::Executing => self.end_execution(
                    now_us,
                    Episode::OUTCOME_ABORTED,
                    "stopped by the teacher",
                    out,
                ),
                Phase::Recording => {
                    self.phase = Phase::Idle;
                    tracing::info!("attractor: recording discarded");
                }
                // A fit the teacher gives up on: its answer, if it ever comes, is ignored, and
                // the last policies stay.
                Phase::Training if self.fit_in_flight.take().is_some() => {
                    self.phase = Phase::Idle;
                    tracing::warn!("attractor: training abandoned by the teacher");
                }
                _ => self.phase = Phase::Idle,
            },
            Teleop::CMD_GO_TO_START if settled => {
                if self.start_pose.is_some() {
                    self.phase = Phase::GoingToStart;
                } else {
                    self.drop_input(DropReason::NoPolicy);
                }
            }
            Teleop::CMD_RESET if settled => {
                for p in self.policies.values_mut() {
                    p.reset_to_trained();
                }
                self.round = 0;
                tracing::info!("attractor: policies reset to the last training");
            }
            // Not while a fit is away: the policies it will install are the ones to save.
            Teleop::CMD_SAVE if !recording && self.phase != Phase::Training => {
                if self.policies.is_empty() {
                    self.drop_input(DropReason::NoPolicy);
                } else {
                    out.requests.push(Request::Save);
                }
            }
            Teleop::CMD_LOAD if settled => out.requests.push(Request::Load),
            // The DMP baseline has no second style: the button does not leave it.
            Teleop::CMD_TOGGLE_STYLE if self.style != CorrectionStyle::Dmp => {
                self.style = match self.style {
                    CorrectionStyle::GammaBounded => CorrectionStyle::AttractorOnly,
                    _ => CorrectionStyle::GammaBounded,
                };
                tracing::info!(style = ?self.style, "attractor: correction style");
            }
            _ => self.drop_input(DropReason::CommandOutOfPhase),
        }
    }

    /// Stops the recording: reports Training with the points to fit, and asks for the fit.
    fn finish_recording(&mut self, now_us: i64, out: &mut Outputs) {
        self.phase = Phase::Training;
        let points = self
            .recorder
            .segments()
            .iter()
            .map(|seg| i32::try_from(FramePolicy::training_points(seg)).unwrap_or(i32::MAX))
            .fold(0i32, i32::saturating_add);
        self.fit_in_flight = Some(PendingFit {
            stop_utime: now_us,
            points,
        });
        tracing::info!(points, "attractor: training");
        out.status = Some(self.status(now_us));
        out.training = Some(TrainingJob {
            segments: self.recorder.segments(),
            start: self
                .recorder
                .start_pose(start_motion_m())
                .unwrap_or((DVec3::ZERO, DQuat::IDENTITY)),
            cfg: self.cfg.clone(),
            style: self.style,
        });
    }

    /// Whether a fit asked for has not come back yet.
    pub fn training_in_flight(&self) -> bool {
        self.fit_in_flight.is_some()
    }

    fn apply_training(&mut self, now_us: i64, outcome: TrainingOutcome, out: &mut Outputs) {
        let Some(PendingFit { stop_utime, .. }) = self.fit_in_flight.take() else {
            tracing::warn!("attractor: a fit came back that no recording waits for; ignored");
            return;
        };
        let duration_s = self.recorder.motion_duration_s(start_motion_m());
        let note = outcome.note();
        let trained = outcome.trained;
        let points: i32 = trained.values().map(|p| p.points() as i32).sum();
        if !trained.is_empty() {
            self.start_pose = Some(outcome.start);
            self.final_frame = outcome.final_frame;
            self.policies = trained;
            self.round = 0;
            if self.cfg.autosave {
                out.requests.push(Request::Save);
            }
        }
        tracing::info!(duration_s, points, %note, "attractor: demonstration finished");
        out.episodes.push(Episode {
            utime: now_us,
            round: 0,
            kind: Episode::KIND_DEMONSTRATION,
            outcome: Episode::OUTCOME_NONE,
            start_utime: self.recording_start_utime,
            end_utime: stop_utime,
            duration_s,
            feedback_s: 0.0,
            points,
            note,
        });
        if self.phase == Phase::Training {
            self.phase = Phase::Idle;
        }
    }

    /// Whether the robot's state has gone stale. Then nothing is commanded: a command computed
    /// from where the robot was is not one to send, and a motion (an execution, a go-to) ends, so
    /// the robot does not set off again by itself when the state comes back.
    fn robot_unseen(&mut self, now_us: i64, out: &mut Outputs) -> bool {
        let timeout_us = (self.cfg.state_timeout_s * 1e6) as i64;
        let stale = self.state_seen_us.is_some_and(|t| now_us - t > timeout_us);
        if !stale {
            if std::mem::take(&mut self.robot_lost) {
                tracing::info!("attractor: robot state back; holding where it is");
            }
            return false;
        }
        if !self.robot_lost {
            self.robot_lost = true;
            tracing::warn!(
                timeout_s = self.cfg.state_timeout_s,
                "attractor: no robot state: not commanding until it is back"
            );
            self.end_execution(now_us, Episode::OUTCOME_ABORTED, "robot state lost", out);
            if self.phase == Phase::GoingToStart {
                self.phase = Phase::Idle;
            }
            // Hold where the robot is found when it is back, not where it was.
            self.hold_pose = None;
        }
        true
    }

    /// A TELEOP the node refused (a second teacher): counted in MUDS_STATUS.dropped_inputs.
    pub fn refuse_teleop(&mut self) {
        self.drop_input(DropReason::SecondTeacher);
    }

    /// Whether the robot's state has gone stale (MUDS_STATUS reports it as `arrested`).
    pub fn robot_lost(&self) -> bool {
        self.robot_lost
    }

    fn end_execution(&mut self, now_us: i64, outcome: i8, note: &str, out: &mut Outputs) {
        let Some(exec) = self.execution.take() else {
            return;
        };
        if let Some(run) = self.dmp_run.take() {
            self.learn_dmp_part(run);
        }
        self.phase = Phase::Idle;
        self.round += 1;
        let kind = if exec.corrected {
            Episode::KIND_CORRECTION_ROUND
        } else {
            Episode::KIND_EXECUTION
        };
        let points: i32 = self.policies.values().map(|p| p.points() as i32).sum();
        out.episodes.push(Episode {
            utime: now_us,
            round: self.round,
            kind,
            outcome,
            start_utime: exec.start_utime,
            end_utime: now_us,
            duration_s: (now_us - exec.start_utime) as f64 * 1e-6,
            feedback_s: exec.feedback_us as f64 / 1e6,
            points,
            note: note.into(),
        });
        if self.cfg.autosave && exec.corrected {
            out.requests.push(Request::Save);
        }
        tracing::info!(
            round = self.round,
            outcome,
            note,
            "attractor: execution ended"
        );
    }

    /// Ends the execution as arrested, saying why, and holds the robot where it is (the
    /// dead-man still held).
    fn arrest(
        &mut self,
        now_us: i64,
        state: &FrankaState,
        pose: (DVec3, DQuat),
        note: &str,
        out: &mut Outputs,
    ) {
        self.end_and_hold(
            now_us,
            state,
            pose,
            (Episode::OUTCOME_ARRESTED, note),
            true,
            out,
        );
    }

    /// Ends the execution with its outcome and why, and holds the robot where it is, with the
    /// dead-man as the pad has it.
    fn end_and_hold(
        &mut self,
        now_us: i64,
        state: &FrankaState,
        (x, q): (DVec3, DQuat),
        (outcome, why): (i8, &str),
        deadman: bool,
        out: &mut Outputs,
    ) {
        self.end_execution(now_us, outcome, why, out);
        out.command = Some(self.command(
            state,
            FrankaCommand::KIND_HOLD,
            x,
            q,
            self.cfg.hold_stiffness,
            deadman,
        ));
    }

    fn command(
        &self,
        state: &FrankaState,
        kind: i8,
        p: DVec3,
        q: DQuat,
        k: f64,
        deadman: bool,
    ) -> FrankaCommand {
        let kr = if kind == FrankaCommand::KIND_COMPLIANT {
            0.0
        } else {
            self.cfg.rotational_stiffness
        };
        FrankaCommand {
            utime: state.utime,
            state_utime: state.utime,
            kind,
            deadman,
            attractor_position: p.to_array(),
            attractor_orientation: quat_to_wxyz(q),
            stiffness_translational: [k; 3],
            stiffness_rotational: [kr; 3],
        }
    }

    fn status(&self, now_us: i64) -> MudsStatus {
        let policy = self.policies.get(&self.frame.frame);
        let q = self
            .last_query
            .as_ref()
            .filter(|_| self.phase == Phase::Executing);
        MudsStatus {
            utime: now_us,
            phase: self.phase.to_lcm(),
            correction_style: match self.style {
                CorrectionStyle::GammaBounded => MudsStatus::STYLE_GAMMA_BOUNDED,
                CorrectionStyle::AttractorOnly => MudsStatus::STYLE_ATTRACTOR_ONLY,
                CorrectionStyle::Dmp => MudsStatus::STYLE_DMP,
            },
            round: self.round,
            frame: self.frame.frame.clone(),
            points: match self.fit_in_flight.as_ref() {
                Some(fit) => fit.points,
                None => policy.map_or(0, |p| p.points() as i32),
            },
            normalised_variance: q.map_or(0.0, |q| q.normalised_variance),
            gamma: q.map_or(1.0, |q| q.gamma),
            alpha: policy.map_or(0.0, |p| p.alpha()),
            attractor_norm: q.map_or(0.0, |q| q.attractor_norm),
            arrested: q.is_some_and(|q| q.arrested) || self.frame.arrest || self.robot_lost,
            dropped_inputs: self.dropped,
            saves: self.saves,
            save_failures: self.save_failures,
        }
    }
}

/// How far the end effector moves before a demonstration counts as begun, m: the policy core's
/// rule, so the taught start, the demonstration's duration and its samples agree.
fn start_motion_m() -> f64 {
    fluentpick_policy::demo::ResampleOptions::default().start_motion
}

mod execution;

#[cfg(test)]
mod tests;
