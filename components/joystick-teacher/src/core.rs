//! The pure teacher: pad events in, TELEOP messages out at a fixed rate. Time is injected (µs).

use crate::events::{Axis, Button, PadEvent};
use crate::mapping::{Mapping, apply_dead_zone};
use fluentpick_lcm::Schedule;
use std::collections::VecDeque;

const US_PER_S: f64 = 1e6;

/// Teaching commands, with the teleop_t CMD_* codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeachCommand {
    None = 0,
    RecordStart = 1,
    RecordStop = 2,
    Execute = 3,
    Stop = 4,
    GoToStart = 5,
    Reset = 6,
    Save = 7,
    Load = 8,
    ToggleStyle = 9,
}

impl TeachCommand {
    pub fn code(self) -> i8 {
        self as i8
    }

    pub fn name(self) -> &'static str {
        match self {
            TeachCommand::None => "none",
            TeachCommand::RecordStart => "record_start",
            TeachCommand::RecordStop => "record_stop",
            TeachCommand::Execute => "execute",
            TeachCommand::Stop => "stop",
            TeachCommand::GoToStart => "go_to_start",
            TeachCommand::Reset => "reset",
            TeachCommand::Save => "save",
            TeachCommand::Load => "load",
            TeachCommand::ToggleStyle => "toggle_style",
        }
    }
}

/// One TELEOP message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Teleop {
    pub utime: i64,
    pub connected: bool,
    pub deadman: bool,
    pub attractor_correction: [f64; 3],
    pub gamma_step: i8,
    pub gripper_step: i8,
    pub command: TeachCommand,
    pub command_sequence: i32,
}

/// Timing of the TELEOP stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeleopTiming {
    pub publish_rate_hz: f64,
    /// A command is repeated (same sequence) in the messages of this window; 0: in one message.
    pub command_hold_s: f64,
    /// Corrections and steps only while the dead-man is held.
    pub corrections_need_deadman: bool,
}

impl Default for TeleopTiming {
    fn default() -> Self {
        Self {
            publish_rate_hz: 100.0,
            command_hold_s: 0.0,
            corrections_need_deadman: true,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct StepKey {
    button: Button,
    /// +1 or −1 on the gamma or gripper step.
    gamma: i8,
    gripper: i8,
    /// Next auto-repeat while held.
    next_repeat_us: Option<i64>,
}

/// The joystick teacher core.
#[derive(Debug, Clone)]
pub struct TeacherCore {
    mapping: Mapping,
    timing: TeleopTiming,
    connected: bool,
    buttons: [bool; Button::ALL.len()],
    axes: [f64; 6],
    steps: [StepKey; 4],
    pending_commands: VecDeque<TeachCommand>,
    pending_gamma: i32,
    pending_gripper: i32,
    command_sequence: i32,
    current_command: Option<(TeachCommand, i64)>,
    publish_schedule: Schedule,
    last_deadman: bool,
    last_connected: bool,
}

impl TeacherCore {
    pub fn new(mapping: Mapping, timing: TeleopTiming) -> Self {
        let s = &mapping.steps;
        let key = |button, gamma, gripper| StepKey {
            button,
            gamma,
            gripper,
            next_repeat_us: None,
        };
        let steps = [
            key(s.gamma_up, 1, 0),
            key(s.gamma_down, -1, 0),
            key(s.gripper_open, 0, 1),
            key(s.gripper_close, 0, -1),
        ];
        Self {
            publish_schedule: Schedule::new(timing.publish_rate_hz),
            mapping,
            timing,
            connected: false,
            buttons: [false; Button::ALL.len()],
            axes: [0.0; 6],
            steps,
            pending_commands: VecDeque::new(),
            pending_gamma: 0,
            pending_gripper: 0,
            command_sequence: 0,
            current_command: None,
            last_deadman: false,
            last_connected: false,
        }
    }

    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    pub fn connected(&self) -> bool {
        self.connected
    }

    /// The dead-man as it reads now: held only on a connected pad.
    pub fn deadman(&self) -> bool {
        self.connected && self.buttons[self.mapping.deadman.index()]
    }

    /// The attractor correction u ∈ [−1, 1]³ as the sticks read now (dead-zone applied).
    pub fn correction(&self) -> [f64; 3] {
        if !self.connected || (self.timing.corrections_need_deadman && !self.deadman()) {
            return [0.0; 3];
        }
        let a = &self.mapping.axes;
        let read = |m: &crate::mapping::AxisMap| {
            (m.scale * apply_dead_zone(self.axes[m.axis.index()], self.mapping.dead_zone))
                .clamp(-1.0, 1.0)
        };
        [read(&a.x), read(&a.y), read(&a.z)]
    }

    /// Feed the events that arrived; returns TELEOP when one is due (the fixed rate, or at once
    /// when the dead-man or the connection changed).
    pub fn step(&mut self, now_us: i64, events: &[PadEvent]) -> Option<Teleop> {
        for ev in events {
            self.apply(now_us, *ev);
        }
        self.repeat_steps(now_us);
        let urgent = self.deadman() != self.last_deadman || self.connected != self.last_connected;
        let due = self.publish_schedule.due(now_us);
        if !(urgent || due) {
            return None;
        }
        Some(self.message(now_us))
    }

    fn apply(&mut self, now_us: i64, ev: PadEvent) {
        match ev {
            PadEvent::Connected => self.connected = true,
            PadEvent::Disconnected => {
                self.connected = false;
                self.release_all();
            }
            PadEvent::Button { button, pressed } => self.set_button(now_us, button, pressed),
            PadEvent::Axis { axis, value } => {
                let value = if value.is_finite() {
                    value.clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                self.axes[axis.index()] = value;
                if let Some(button) = axis.button() {
                    self.set_button(now_us, button, value >= self.mapping.trigger_threshold);
                }
            }
        }
    }

    fn release_all(&mut self) {
        self.buttons = [false; Button::ALL.len()];
        self.axes = [0.0; 6];
        for k in &mut self.steps {
            k.next_repeat_us = None;
        }
        self.pending_gamma = 0;
        self.pending_gripper = 0;
    }

    fn set_button(&mut self, now_us: i64, button: Button, pressed: bool) {
        if !self.connected {
            return;
        }
        let was = std::mem::replace(&mut self.buttons[button.index()], pressed);
        if was == pressed {
            return;
        }
        let repeat_delay_us = (self.mapping.steps.repeat_delay_s * US_PER_S) as i64;
        let repeats = self.mapping.steps.repeat_interval_s > 0.0;
        if let Some(i) = self.steps.iter().position(|k| k.button == button) {
            if pressed {
                let k = self.steps[i];
                self.queue_step(k.gamma, k.gripper);
                self.steps[i].next_repeat_us = repeats.then_some(now_us + repeat_delay_us);
            } else {
                self.steps[i].next_repeat_us = None;
            }
        }
        if pressed {
            if let Some(cmd) = self.command_for(button) {
                self.pending_commands.push_back(cmd);
            }
        }
    }

    fn queue_step(&mut self, gamma: i8, gripper: i8) {
        if self.timing.corrections_need_deadman && !self.deadman() {
            return;
        }
        self.pending_gamma += i32::from(gamma);
        self.pending_gripper += i32::from(gripper);
    }

    fn repeat_steps(&mut self, now_us: i64) {
        let interval_us = ((self.mapping.steps.repeat_interval_s * US_PER_S) as i64).max(1);
        for i in 0..self.steps.len() {
            while let Some(t) = self.steps[i].next_repeat_us.filter(|t| now_us >= *t) {
                let k = self.steps[i];
                self.queue_step(k.gamma, k.gripper);
                self.steps[i].next_repeat_us = Some(t + interval_us);
            }
        }
    }

    fn command_for(&self, button: Button) -> Option<TeachCommand> {
        let c = &self.mapping.commands;
        [
            (c.record_start, TeachCommand::RecordStart),
            (c.record_stop, TeachCommand::RecordStop),
            (c.execute, TeachCommand::Execute),
            (c.stop, TeachCommand::Stop),
            (c.go_to_start, TeachCommand::GoToStart),
            (c.reset, TeachCommand::Reset),
            (c.save, TeachCommand::Save),
            (c.load, TeachCommand::Load),
            (c.toggle_style, TeachCommand::ToggleStyle),
        ]
        .into_iter()
        .find(|(b, _)| *b == button)
        .map(|(_, cmd)| cmd)
    }

    fn message(&mut self, now_us: i64) -> Teleop {
        // One step per message, so every non-zero message is exactly one step.
        let take = |pending: &mut i32| {
            let s = pending.signum();
            *pending -= s;
            s as i8
        };
        let gamma_step = take(&mut self.pending_gamma);
        let gripper_step = take(&mut self.pending_gripper);
        if self
            .current_command
            .is_some_and(|(_, until)| now_us >= until)
        {
            self.current_command = None;
        }
        if self.current_command.is_none() {
            if let Some(cmd) = self.pending_commands.pop_front() {
                self.command_sequence = self.command_sequence.wrapping_add(1);
                let hold_us = (self.timing.command_hold_s * US_PER_S) as i64;
                // With no hold the command lives in exactly this message.
                self.current_command = Some((cmd, now_us + hold_us.max(1)));
            }
        }
        let command = self.current_command.map_or(TeachCommand::None, |(c, _)| c);
        self.last_deadman = self.deadman();
        self.last_connected = self.connected;
        Teleop {
            utime: now_us,
            connected: self.connected,
            deadman: self.deadman(),
            attractor_correction: self.correction(),
            gamma_step,
            gripper_step,
            command,
            command_sequence: self.command_sequence,
        }
    }
}

/// Which stick axis drives which correction component, for documentation and tools.
pub fn describe_axes(m: &Mapping) -> [(char, Axis, f64); 3] {
    [
        ('x', m.axes.x.axis, m.axes.x.scale),
        ('y', m.axes.y.axis, m.axes.y.scale),
        ('z', m.axes.z.axis, m.axes.z.scale),
    ]
}

#[cfg(test)]
#[path = "core_tests.rs"]
mod tests;
