//! The attractor generator on the bus: feeds the core from FRANKA_STATE, ACTIVE_FRAME and
//! TELEOP, publishes what it returns, and does the file I/O the core asks for.

use crate::config::AttractorConfig;
use crate::core::{AttractorCore, Inputs, Outputs, Request};
use crate::store::{load_policies, save_policies};
use crate::training::{TrainingJob, TrainingOutcome};
use fluentpick_lcm::{Lcm, LcmError, Schedule, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick::{ActiveFrame, FrankaState, Teleop};
use fluentpick_node::commander::{Admission, Commander};
use fluentpick_node::{Node, NodeError, Ports};
use std::sync::mpsc;

/// Where a stopped recording's fit runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitRunner {
    /// In the step that asked for it: the fit takes no time on the injected clock (lockstep,
    /// replay), so a run depends only on its inputs.
    Inline,
    /// On a thread of its own, while the node keeps holding the robot and publishing (live).
    Thread,
}

/// How long a stopping node waits for a fit still running (N = 2000 takes about 10 s).
const FIT_GRACE: std::time::Duration = std::time::Duration::from_secs(60);

/// At most this many TELEOP messages are taken per tick; the rest wait for the next tick.
const TELEOP_PER_TICK: usize = 64;

/// A teacher silent this long may be replaced by another: the pad's dead-man timeout is 0.25 s.
const TEACHER_HANDOVER_MS: f64 = 1000.0;

pub struct AttractorNode {
    core: AttractorCore,
    lcm: Lcm,
    fits: FitRunner,
    state: TypedSubscription<FrankaState>,
    frame: TypedSubscription<ActiveFrame>,
    teleop: TypedSubscription<Teleop>,
    teleop_buf: Vec<Teleop>,
    /// One teacher at a time: a second pad on TELEOP is refused and reported (docs/SECURITY.md).
    teacher: Commander,
    second_teacher_warn: fluentpick_lcm::RateLimit,
    /// Where a fit running on its own thread (live) sends its outcome.
    running_fit: Option<mpsc::Receiver<TrainingOutcome>>,
}

impl std::fmt::Debug for AttractorNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AttractorNode")
            .field("core", &self.core)
            .finish_non_exhaustive()
    }
}

impl AttractorNode {
    pub fn new(cfg: AttractorConfig, lcm: &Lcm, fits: FitRunner) -> Result<Self, LcmError> {
        let ch = &cfg.channels;
        let mut core = AttractorCore::new(cfg.clone());
        if cfg.load_on_start {
            load_saved(&mut core, &cfg.policy_dir);
        }
        Ok(Self {
            state: lcm.subscribe_typed(&literal_channel(&ch.franka_state))?,
            frame: lcm.subscribe_typed(&literal_channel(&ch.active_frame))?,
            teleop: lcm.subscribe_typed(&literal_channel(&ch.teleop))?,
            core,
            lcm: lcm.clone(),
            fits,
            teleop_buf: Vec::with_capacity(TELEOP_PER_TICK),
            teacher: Commander::new(Vec::new(), TEACHER_HANDOVER_MS),
            second_teacher_warn: fluentpick_lcm::RateLimit::new(std::time::Duration::from_secs(1)),
            running_fit: None,
        })
    }

    /// Waits up to `timeout` for a fit running on its thread and installs it (saving it when
    /// autosave is on), so that stopping the node right after a recording keeps it.
    pub fn finish_background_fit(&mut self, timeout: std::time::Duration) -> Result<(), LcmError> {
        let Some(rx) = self.running_fit.take() else {
            return Ok(());
        };
        if !self.core.training_in_flight() {
            // The teacher abandoned it: nothing waits for its answer.
            return Ok(());
        }
        tracing::info!("attractor: waiting for the fit before stopping");
        let outcome = rx.recv_timeout(timeout).unwrap_or_else(|e| {
            tracing::error!(error = %e, "attractor: the fit did not come back; demonstration lost");
            TrainingOutcome::lost("the node stopped before the fit came back")
        });
        let now = fluentpick_lcm::now_utime();
        let out = self.core.step(now, Inputs::training(outcome));
        self.publish(now, out)
    }

    pub fn core(&self) -> &AttractorCore {
        &self.core
    }

    pub fn core_mut(&mut self) -> &mut AttractorCore {
        &mut self.core
    }

    /// One tick at `now_us` (simulated or wall time): drain inputs, step, publish.
    pub fn step(&mut self, now_us: i64) -> Result<(), LcmError> {
        let state = self.state.latest().map(|(_, s)| s);
        let frame = self.frame.latest().map(|(_, f)| f);
        self.teleop_buf.clear();
        while self.teleop_buf.len() < TELEOP_PER_TICK {
            let Some((t, sender)) = self.teleop.try_recv_from() else {
                break;
            };
            match self.teacher.admit(now_us, sender) {
                Admission::Admitted => self.teleop_buf.push(t),
                Admission::SecondCommander { sender, commander } => {
                    self.core.refuse_teleop();
                    if let Some(suppressed) = self.second_teacher_warn.check() {
                        tracing::warn!(%sender, %commander, suppressed, "attractor: a second teacher on TELEOP refused; following the first until it falls silent");
                    }
                }
                Admission::NotAllowed(_) => self.core.refuse_teleop(),
            }
        }
        let training = self.collect_fit();
        let out = self.core.step(
            now_us,
            Inputs {
                state: state.as_ref(),
                frame: frame.as_ref(),
                teleop: &self.teleop_buf,
                training,
            },
        );
        self.publish(now_us, out)
    }

    /// A fit running on its thread that has finished (or whose thread died).
    fn collect_fit(&mut self) -> Option<TrainingOutcome> {
        let outcome = match self.running_fit.as_ref()?.try_recv() {
            Ok(outcome) => outcome,
            Err(mpsc::TryRecvError::Empty) => return None,
            Err(mpsc::TryRecvError::Disconnected) => {
                tracing::error!("attractor: the fit thread ended without an answer");
                TrainingOutcome::lost("the fit thread ended without an answer")
            }
        };
        self.running_fit = None;
        Some(outcome)
    }

    /// Publishes the outputs, does the file I/O asked for, then starts the fit asked for: after
    /// the Training status is out, so a monitor sees it before an inline fit blocks the loop.
    fn publish(&mut self, now_us: i64, mut out: Outputs) -> Result<(), LcmError> {
        let ch = &self.core.config().channels;
        if let Some(cmd) = &out.command {
            self.lcm.publish(&ch.franka_command, cmd)?;
        }
        if let Some(t) = &out.gripper_target {
            self.lcm.publish(&ch.gripper_target, t)?;
        }
        if let Some(s) = &out.status {
            self.lcm.publish(&ch.muds_status, s)?;
        }
        for e in &out.episodes {
            self.lcm.publish(&ch.episode, e)?;
        }
        for req in std::mem::take(&mut out.requests) {
            self.handle(req);
        }
        let Some(job) = out.training else {
            return Ok(());
        };
        match self.fits {
            FitRunner::Inline => self.fit_inline(now_us, job),
            FitRunner::Thread => self.start_fit_thread(now_us, job),
        }
    }

    fn fit_inline(&mut self, now_us: i64, job: TrainingJob) -> Result<(), LcmError> {
        let out = self.core.step(now_us, Inputs::training(job.run()));
        self.publish(now_us, out)
    }

    fn start_fit_thread(&mut self, now_us: i64, job: TrainingJob) -> Result<(), LcmError> {
        // The job goes to the thread once it exists, so a failed spawn still has it here.
        let (job_tx, job_rx) = mpsc::channel::<TrainingJob>();
        let (tx, rx) = mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("attractor-fit".into())
            .spawn(move || {
                if let Ok(job) = job_rx.recv() {
                    let _ = tx.send(job.run());
                }
            });
        match spawned {
            Ok(_) => {
                // The thread holds the receiver until it has the job: the send cannot fail.
                let _ = job_tx.send(job);
                self.running_fit = Some(rx);
                Ok(())
            }
            Err(e) => {
                // No thread to be had: fit in the loop rather than lose the demonstration.
                tracing::warn!(error = %e, "attractor: no fit thread; fitting in the loop");
                self.fit_inline(now_us, job)
            }
        }
    }

    /// Save and load never stop the node: a failure is logged and the policies in memory stay.
    /// (A load at start: see [`load_saved`].)
    fn handle(&mut self, req: Request) {
        let dir = self.core.config().policy_dir.clone();
        match req {
            Request::Save => match save_policies(&dir, self.core.policies()) {
                Ok(n) => {
                    self.core.note_save(true);
                    tracing::info!(dir = %dir.display(), frames = n, "attractor: policies saved")
                }
                Err(e) => {
                    self.core.note_save(false);
                    tracing::error!(dir = %dir.display(), error = %e, "attractor: save failed")
                }
            },
            Request::Load => match load_policies(&dir) {
                Ok(p) if !p.is_empty() => {
                    tracing::info!(dir = %dir.display(), frames = p.len(), "attractor: policies loaded");
                    self.core.install_policies(p);
                }
                Ok(_) => tracing::warn!(dir = %dir.display(), "attractor: no policies to load"),
                Err(e) => {
                    tracing::error!(dir = %dir.display(), error = %e, "attractor: load failed")
                }
            },
        }
    }
}

/// The policies of the last whole save in `dir`, installed at start. Nothing saved there yet is
/// the usual first start; a save that does not load is logged and the node starts empty (the
/// files stay for a person to look at; a new save replaces them).
fn load_saved(core: &mut AttractorCore, dir: &std::path::Path) {
    if !dir.is_dir() {
        tracing::info!(dir = %dir.display(), "attractor: no saved policies; starting without");
        return;
    }
    match load_policies(dir) {
        Ok(p) if !p.is_empty() => {
            tracing::info!(dir = %dir.display(), frames = p.len(), "attractor: saved policies loaded at start");
            core.install_policies(p);
        }
        Ok(_) => {
            tracing::info!(dir = %dir.display(), "attractor: no saved policies; starting without")
        }
        Err(e) => {
            tracing::error!(dir = %dir.display(), error = %e, "attractor: saved policies do not load; starting without")
        }
    }
}

impl Node for AttractorNode {
    fn name(&self) -> &str {
        "attractor"
    }

    fn ports(&self) -> Ports {
        let ch = &self.core.config().channels;
        Ports::new(
            [&ch.franka_state, &ch.active_frame, &ch.teleop],
            [
                &ch.franka_command,
                &ch.gripper_target,
                &ch.muds_status,
                &ch.episode,
            ],
        )
    }

    /// At the command rate: the core acts on nothing finer.
    fn period_us(&self) -> i64 {
        Schedule::new(self.core.config().command_rate_hz).period_us()
    }

    fn step(&mut self, now_us: i64) -> Result<(), NodeError> {
        Ok(AttractorNode::step(self, now_us)?)
    }

    /// A fit still running is waited for and installed, so stopping the node right after a
    /// recording keeps it.
    fn finish(&mut self, _now_us: i64) -> Result<(), NodeError> {
        Ok(self.finish_background_fit(FIT_GRACE)?)
    }
}
