//! The attractor generator on the bus: feeds the core from FRANKA_STATE, ACTIVE_FRAME and
//! TELEOP, publishes what it returns, and does the file I/O the core asks for.

use crate::config::AttractorConfig;
use crate::core::{AttractorCore, Inputs, Outputs, Request};
use crate::store::{load_policies, save_policies};
use crate::training::{TrainingJob, TrainingOutcome};
use fluentpick_lcm::{Lcm, LcmError, TypedSubscription};
use fluentpick_msgs::fluentpick::{ActiveFrame, FrankaState, Teleop};
use std::sync::mpsc;

/// Channel names (the data flow of docs/ARCHITECTURE.md).
pub mod channels {
    pub const FRANKA_STATE: &str = "FRANKA_STATE";
    pub const FRANKA_COMMAND: &str = "FRANKA_COMMAND";
    pub const ACTIVE_FRAME: &str = "ACTIVE_FRAME";
    pub const TELEOP: &str = "TELEOP";
    pub const GRIPPER_TARGET: &str = "GRIPPER_TARGET";
    pub const MUDS_STATUS: &str = "MUDS_STATUS";
    pub const EPISODE: &str = "EPISODE";
}

/// How long a stopping node waits for a fit still running (N = 2000 takes about 10 s).
const FIT_GRACE: std::time::Duration = std::time::Duration::from_secs(60);

/// At most this many TELEOP messages are taken per tick; the rest wait for the next tick.
const TELEOP_PER_TICK: usize = 64;

pub struct AttractorNode {
    core: AttractorCore,
    lcm: Lcm,
    state: TypedSubscription<FrankaState>,
    frame: TypedSubscription<ActiveFrame>,
    teleop: TypedSubscription<Teleop>,
    teleop_buf: Vec<Teleop>,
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
    pub fn new(cfg: AttractorConfig, lcm: &Lcm) -> Result<Self, LcmError> {
        Ok(Self {
            core: AttractorCore::new(cfg),
            lcm: lcm.clone(),
            state: lcm.subscribe_typed(channels::FRANKA_STATE)?,
            frame: lcm.subscribe_typed(channels::ACTIVE_FRAME)?,
            teleop: lcm.subscribe_typed(channels::TELEOP)?,
            teleop_buf: Vec::with_capacity(TELEOP_PER_TICK),
            running_fit: None,
        })
    }

    /// From now on, fits run on a thread of their own, so the loop keeps holding the robot and
    /// publishing while one runs (live). Off by default: in lockstep the fit takes no
    /// simulated time.
    pub fn enable_background_fit(&mut self) {
        self.core.take_fits_out();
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
        let out = self
            .core
            .install_training(fluentpick_lcm::now_utime(), outcome);
        self.publish(out)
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
            match self.teleop.try_recv() {
                Some((_, t)) => self.teleop_buf.push(t),
                None => break,
            }
        }
        self.collect_fit(now_us)?;
        let out = self.core.step(
            now_us,
            Inputs {
                state: state.as_ref(),
                frame: frame.as_ref(),
                teleop: &self.teleop_buf,
            },
        );
        self.publish(out)?;
        // The fit starts once the Training status is out, so a monitor sees it.
        if self.core.training_pending() {
            if self.core.fits_taken_out() {
                self.start_background_fit(now_us)?;
            } else {
                let out = self.core.finish_training(now_us);
                self.publish(out)?;
            }
        }
        Ok(())
    }

    fn start_background_fit(&mut self, now_us: i64) -> Result<(), LcmError> {
        let Some(job) = self.core.take_training_job() else {
            return Ok(());
        };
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
                let out = self.core.install_training(now_us, job.run());
                self.publish(out)
            }
        }
    }

    /// Installs a background fit that has finished.
    fn collect_fit(&mut self, now_us: i64) -> Result<(), LcmError> {
        let Some(rx) = &self.running_fit else {
            return Ok(());
        };
        let outcome = match rx.try_recv() {
            Ok(outcome) => outcome,
            Err(mpsc::TryRecvError::Empty) => return Ok(()),
            Err(mpsc::TryRecvError::Disconnected) => {
                tracing::error!("attractor: the fit thread ended without an answer");
                TrainingOutcome::lost("the fit thread ended without an answer")
            }
        };
        self.running_fit = None;
        let out = self.core.install_training(now_us, outcome);
        self.publish(out)
    }

    fn publish(&mut self, out: Outputs) -> Result<(), LcmError> {
        if let Some(cmd) = &out.command {
            self.lcm.publish(channels::FRANKA_COMMAND, cmd)?;
        }
        if let Some(t) = &out.gripper_target {
            self.lcm.publish(channels::GRIPPER_TARGET, t)?;
        }
        if let Some(s) = &out.status {
            self.lcm.publish(channels::MUDS_STATUS, s)?;
        }
        for e in &out.episodes {
            self.lcm.publish(channels::EPISODE, e)?;
        }
        for req in out.requests {
            self.handle(req);
        }
        Ok(())
    }

    /// Save and load never stop the node: a failure is logged and the policies in memory stay.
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

    /// Live: steps on wall time at the command rate until `stop` is set.
    pub fn run_live(&mut self, stop: &std::sync::atomic::AtomicBool) -> Result<(), LcmError> {
        let period = std::time::Duration::from_secs_f64(1.0 / self.core.config().command_rate_hz);
        let mut next = std::time::Instant::now();
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            self.step(fluentpick_lcm::now_utime())?;
            next += period;
            let now = std::time::Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                next = now;
            }
        }
        self.finish_background_fit(FIT_GRACE)
    }
}

/// Runs the generator on wall time until `stop` is set.
pub fn run_live_until(
    cfg: AttractorConfig,
    lcm: Lcm,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<(), LcmError> {
    let mut node = AttractorNode::new(cfg, &lcm)?;
    node.enable_background_fit();
    node.run_live(stop)
}
