//! The bus node: a gamepad source in, TELEOP out at 100 Hz; MUDS_STATUS and EPISODE in for the
//! status line, shown on the terminal when configured.

use crate::config::{Config, ConfigError, SourceKind};
use crate::core::{TeacherCore, Teleop};
use crate::events::PadEvent;
use crate::hand::HandDriver;
use crate::script::{ScriptError, ScriptSource};
use crate::source::{GamepadSource, NoSource};
use crate::status::{EpisodeView, StatusView, status_line, tty_frame};
use fluentpick_lcm::{Lcm, LcmError, TypedSubscription, literal_channel};
use fluentpick_msgs::fluentpick::{Episode, FrankaState, MudsStatus, SimHand, Teleop as TeleopMsg};
use fluentpick_node::{Node, Ports};
use std::io::{IsTerminal, Write};

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Lcm(#[from] LcmError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("`script`: {0}")]
    Script(#[from] ScriptError),
    #[error(
        "source = \"gamepad\" needs a build with the `gamepad` feature \
         (cargo build --features gamepad; it needs libudev-dev); or set source = \"keyboard\" \
         or \"script\""
    )]
    NoGamepadSupport,
    #[error("starting the gamepad thread: {0}")]
    Gamepad(std::io::Error),
    #[error("the keyboard pad: {0}")]
    Keyboard(std::io::Error),
}

/// The source the config names.
pub fn make_source(cfg: &Config) -> Result<Box<dyn GamepadSource>, NodeError> {
    match cfg.source {
        SourceKind::None => Ok(Box::new(NoSource)),
        SourceKind::Script => Ok(Box::new(ScriptSource::load(&cfg.script)?)),
        SourceKind::Keyboard => Ok(Box::new(
            crate::keyboard::KeyboardSource::start().map_err(NodeError::Keyboard)?,
        )),
        #[cfg(feature = "gamepad")]
        SourceKind::Gamepad => Ok(Box::new(
            crate::gilrs_source::GilrsSource::start().map_err(NodeError::Gamepad)?,
        )),
        #[cfg(not(feature = "gamepad"))]
        SourceKind::Gamepad => Err(NodeError::NoGamepadSupport),
    }
}

/// The joystick teacher on the bus.
pub struct TeacherNode {
    core: TeacherCore,
    source: Box<dyn GamepadSource>,
    lcm: Lcm,
    channel_out: String,
    status_sub: TypedSubscription<MudsStatus>,
    episode_sub: TypedSubscription<Episode>,
    status: Option<StatusView>,
    last_episode: Option<EpisodeView>,
    events: Vec<PadEvent>,
    published: u64,
    ports: Ports,
    /// When the status line is shown on the terminal (stdout), its pace.
    terminal_status: Option<fluentpick_lcm::Schedule>,
    /// The simulator's demonstrating hand, when `[sim_hand]` is enabled.
    hand: Option<Hand>,
}

/// The hand's driver and its bus ends.
struct Hand {
    driver: HandDriver,
    channel: String,
    state_sub: TypedSubscription<FrankaState>,
    ee: Option<[f64; 3]>,
}

impl std::fmt::Debug for TeacherNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TeacherNode")
            .field("source", &self.source.describe())
            .field("published", &self.published)
            .finish_non_exhaustive()
    }
}

impl TeacherNode {
    /// With the source the config names.
    pub fn new(cfg: Config, lcm: &Lcm) -> Result<Self, NodeError> {
        let source = make_source(&cfg)?;
        Self::with_source(cfg, lcm, source)
    }

    /// With a given source (tests: a [`crate::MemorySource`]).
    pub fn with_source(
        cfg: Config,
        lcm: &Lcm,
        source: Box<dyn GamepadSource>,
    ) -> Result<Self, NodeError> {
        let mapping = cfg.load_mapping()?;
        tracing::info!(
            source = source.describe(),
            mapping = mapping.name,
            "joystick teacher"
        );
        let ch = &cfg.channels;
        let h = &cfg.sim_hand;
        let ports = if h.enabled {
            Ports::new(
                [&ch.muds_status, &ch.episode, &h.franka_state],
                [&ch.teleop, &h.channel],
            )
        } else {
            Ports::new([&ch.muds_status, &ch.episode], [&ch.teleop])
        };
        let show = cfg.status_line && std::io::stdout().is_terminal();
        let hand = if h.enabled {
            Some(Hand {
                driver: HandDriver::new(h.clone()),
                channel: h.channel.clone(),
                state_sub: lcm.subscribe_typed(&literal_channel(&h.franka_state))?,
                ee: None,
            })
        } else {
            None
        };
        Ok(Self {
            hand,
            ports,
            terminal_status: show.then(|| fluentpick_lcm::Schedule::new(cfg.status_rate_hz)),
            core: TeacherCore::new(mapping, cfg.timing()),
            source,
            lcm: lcm.clone(),
            status_sub: lcm.subscribe_typed(&literal_channel(&cfg.channels.muds_status))?,
            episode_sub: lcm.subscribe_typed(&literal_channel(&cfg.channels.episode))?,
            channel_out: cfg.channels.teleop,
            status: None,
            last_episode: None,
            events: Vec::new(),
            published: 0,
        })
    }

    pub fn core(&self) -> &TeacherCore {
        &self.core
    }

    pub fn published(&self) -> u64 {
        self.published
    }

    /// The current status line (without terminal control characters).
    pub fn status_line(&self) -> String {
        status_line(self.status.as_ref(), self.last_episode.as_ref())
    }

    /// Polls the source and the status channels; publishes TELEOP when due.
    pub fn step(&mut self, now_us: i64) -> Result<Option<Teleop>, NodeError> {
        while let Some((_, s)) = self.status_sub.try_recv() {
            let mut view = StatusView {
                phase: s.phase,
                round: s.round,
                gamma: s.gamma,
                normalised_variance: s.normalised_variance,
                arrested: s.arrested,
                frame: s.frame,
                correction_style: s.correction_style,
                saves: s.saves,
                save_failures: s.save_failures,
                last_save_failed: false,
            };
            view.follow_saves(self.status.as_ref());
            self.status = Some(view);
        }
        while let Some((_, e)) = self.episode_sub.try_recv() {
            self.last_episode = Some(EpisodeView {
                kind: e.kind,
                outcome: e.outcome,
                round: e.round,
                duration_s: e.duration_s,
            });
        }
        self.events.clear();
        self.source.poll(now_us, &mut self.events);
        let Some(t) = self.core.step(now_us, &self.events) else {
            return Ok(None);
        };
        self.lcm.publish(&self.channel_out, &to_msg(&t))?;
        self.published += 1;
        let recording = self
            .status
            .as_ref()
            .is_some_and(|s| s.phase == MudsStatus::PHASE_RECORDING);
        if let Some(hand) = self.hand.as_mut() {
            if let Some((_, s)) = hand.state_sub.latest() {
                hand.ee = Some(s.position);
            }
            if let Some(c) = hand
                .driver
                .step(now_us, recording, hand.ee, t.attractor_correction)
            {
                let msg = SimHand {
                    utime: now_us,
                    active: c.active,
                    target_position: c.target,
                    stiffness: c.stiffness,
                    max_force: c.max_force,
                    // The pad's stick moves the hand; it has no axis to turn it with.
                    ..Default::default()
                };
                self.lcm.publish(&hand.channel, &msg)?;
            }
        }
        Ok(Some(t))
    }
}

pub fn to_msg(t: &Teleop) -> TeleopMsg {
    TeleopMsg {
        utime: t.utime,
        connected: t.connected,
        deadman: t.deadman,
        attractor_correction: t.attractor_correction,
        gamma_step: t.gamma_step,
        gripper_step: t.gripper_step,
        command: t.command.code(),
        command_sequence: t.command_sequence,
    }
}

impl Node for TeacherNode {
    fn name(&self) -> &str {
        "joystick-teacher"
    }

    fn ports(&self) -> Ports {
        self.ports.clone()
    }

    /// The pad is polled every millisecond; TELEOP goes out at its own rate.
    fn period_us(&self) -> i64 {
        1000
    }

    fn step(&mut self, now_us: i64) -> Result<(), fluentpick_node::NodeError> {
        TeacherNode::step(self, now_us)?;
        if let Some(schedule) = self.terminal_status.as_mut() {
            if schedule.due(now_us) {
                let mut out = std::io::stdout().lock();
                let _ = write!(out, "{}", tty_frame(&self.status_line()));
                let _ = out.flush();
            }
        }
        Ok(())
    }

    fn finish(&mut self, _now_us: i64) -> Result<(), fluentpick_node::NodeError> {
        if self.terminal_status.is_some() {
            println!();
        }
        Ok(())
    }
}
