//! The terminal's keyboard as a pad, for someone without one: keys become the F710's buttons
//! and sticks, so the mapping and the core treat them as the pad's.
//!
//! | keys | pad | teaching (default mapping) |
//! |---|---|---|
//! | space | right trigger, toggled | dead-man |
//! | ↑ ↓ or w s | left stick y | x (away from / toward the base) |
//! | ← → or a d | left stick x | y |
//! | r f | right stick y | z up / down |
//! | o c | right / left bumper | gripper open / close step |
//! | + − | d-pad up / down | γ step |
//! | b n | west / north | start / stop recording |
//! | e x | south / east | execute / stop |
//! | g z | start / select | go to start / reset the corrections |
//! | k l | d-pad right / left | save / load the policies |
//! | t | right thumb | toggle the correction style |
//!
//! A terminal reports presses only (and repeats while a key is held), so a stick deflection
//! lasts [`AXIS_HOLD_US`] after the key's last report, and a button is released after
//! [`BUTTON_HOLD_US`]. The terminal is put in cbreak mode (no echo, no line buffering) by hand
//! with termios: a full raw mode would also take Ctrl-C, which must stay the signal that stops
//! the node.

use crate::events::{Axis, Button, PadEvent};
use crate::source::GamepadSource;
use std::io::IsTerminal;

/// A held key repeats every ~30 ms after a first delay of ~0.5 s (the usual X11 and console
/// settings): the deflection must outlast that delay, or the stick would drop between the
/// first press and the repeats.
pub const AXIS_HOLD_US: i64 = 550_000;
/// Shorter than the mapping's repeat delay (0.5 s), so one press is one step.
pub const BUTTON_HOLD_US: i64 = 100_000;

/// A key as the terminal reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    Char(char),
    Up,
    Down,
    Left,
    Right,
}

/// Key reports to pad events (pure; time injected).
#[derive(Debug, Default)]
pub struct KeyPad {
    deadman: bool,
    /// (axis, until) for deflected axes.
    axes: Vec<(Axis, i64)>,
    /// Buttons pressed, with when they are released.
    buttons: Vec<(Button, i64)>,
}

impl KeyPad {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn deadman(&self) -> bool {
        self.deadman
    }

    /// The events of one key report; keys outside the layout do nothing.
    pub fn press(&mut self, key: Key, now_us: i64, out: &mut Vec<PadEvent>) {
        let stick = |axis, value| Some((axis, value));
        let deflect = match key {
            Key::Up | Key::Char('w') => stick(Axis::LeftStickY, 1.0),
            Key::Down | Key::Char('s') => stick(Axis::LeftStickY, -1.0),
            Key::Left | Key::Char('a') => stick(Axis::LeftStickX, -1.0),
            Key::Right | Key::Char('d') => stick(Axis::LeftStickX, 1.0),
            Key::Char('r') => stick(Axis::RightStickY, 1.0),
            Key::Char('f') => stick(Axis::RightStickY, -1.0),
            _ => None,
        };
        if let Some((axis, value)) = deflect {
            out.push(PadEvent::Axis { axis, value });
            self.axes.retain(|(a, _)| *a != axis);
            self.axes.push((axis, now_us + AXIS_HOLD_US));
            return;
        }
        if key == Key::Char(' ') {
            self.deadman = !self.deadman;
            out.push(PadEvent::Button {
                button: Button::RightTrigger,
                pressed: self.deadman,
            });
            return;
        }
        let button = match key {
            Key::Char('o') => Button::RightBumper,
            Key::Char('c') => Button::LeftBumper,
            Key::Char('+' | '=') => Button::DpadUp,
            Key::Char('-') => Button::DpadDown,
            Key::Char('b') => Button::West,
            Key::Char('n') => Button::North,
            Key::Char('e') => Button::South,
            Key::Char('x') => Button::East,
            Key::Char('g') => Button::Start,
            Key::Char('z') => Button::Select,
            Key::Char('k') => Button::DpadRight,
            Key::Char('l') => Button::DpadLeft,
            Key::Char('t') => Button::RightThumb,
            _ => return,
        };
        if self.buttons.iter().any(|(b, _)| *b == button) {
            return; // a repeat while it is still pressed
        }
        out.push(PadEvent::Button {
            button,
            pressed: true,
        });
        self.buttons.push((button, now_us + BUTTON_HOLD_US));
    }

    /// Releases what has been held long enough.
    pub fn tick(&mut self, now_us: i64, out: &mut Vec<PadEvent>) {
        self.axes.retain(|(axis, until)| {
            let keep = now_us < *until;
            if !keep {
                out.push(PadEvent::Axis {
                    axis: *axis,
                    value: 0.0,
                });
            }
            keep
        });
        self.buttons.retain(|(button, until)| {
            let keep = now_us < *until;
            if !keep {
                out.push(PadEvent::Button {
                    button: *button,
                    pressed: false,
                });
            }
            keep
        });
    }
}

/// Splits what the terminal sent into keys (arrows are `ESC [ A`…`D`).
pub fn parse_keys(bytes: &[u8]) -> Vec<Key> {
    let mut keys = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i..] {
            [0x1b, b'[', c, ..] if (b'A'..=b'D').contains(&c) => {
                keys.push(match c {
                    b'A' => Key::Up,
                    b'B' => Key::Down,
                    b'C' => Key::Right,
                    _ => Key::Left,
                });
                i += 3;
            }
            [b, ..] => {
                if b.is_ascii() && !b.is_ascii_control() || b == b' ' {
                    keys.push(Key::Char(char::from(b).to_ascii_lowercase()));
                }
                i += 1;
            }
            [] => break,
        }
    }
    keys
}

/// The terminal in cbreak mode while the source lives.
pub struct KeyboardSource {
    pad: KeyPad,
    saved: libc::termios,
    /// The keyboard is a pad that is always there: connected at the first poll.
    announced: bool,
}

impl std::fmt::Debug for KeyboardSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KeyboardSource").finish_non_exhaustive()
    }
}

impl KeyboardSource {
    /// Takes the terminal on stdin; an error if stdin is not one.
    pub fn start() -> std::io::Result<Self> {
        if !std::io::stdin().is_terminal() {
            return Err(std::io::Error::other(
                "source = \"keyboard\" reads keys from a terminal, and stdin is not one",
            ));
        }
        // SAFETY: termios is plain data; tcgetattr fills it for fd 0, checked below.
        let mut saved: libc::termios = unsafe { std::mem::zeroed() };
        if unsafe { libc::tcgetattr(0, &mut saved) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let mut cbreak = saved;
        cbreak.c_lflag &= !(libc::ICANON | libc::ECHO);
        // Reads return at once, with what is there (possibly nothing).
        cbreak.c_cc[libc::VMIN] = 0;
        cbreak.c_cc[libc::VTIME] = 0;
        // SAFETY: a valid termios for fd 0.
        if unsafe { libc::tcsetattr(0, libc::TCSANOW, &cbreak) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        eprintln!(
            "keyboard pad: space dead-man, arrows/wasd x-y, r/f z, o/c gripper, +/- γ, \
             b/n record, e/x execute/stop, g go to start, z reset, k/l save/load, t style; Ctrl-C quits"
        );
        Ok(KeyboardSource {
            pad: KeyPad::new(),
            saved,
            announced: false,
        })
    }
}

impl Drop for KeyboardSource {
    fn drop(&mut self) {
        // SAFETY: restores the settings read at start.
        unsafe { libc::tcsetattr(0, libc::TCSANOW, &self.saved) };
    }
}

impl GamepadSource for KeyboardSource {
    fn poll(&mut self, now_us: i64, out: &mut Vec<PadEvent>) {
        if !std::mem::replace(&mut self.announced, true) {
            out.push(PadEvent::Connected);
        }
        let mut buf = [0u8; 64];
        loop {
            // SAFETY: reads at most buf.len() bytes into buf; VMIN = 0 makes it non-blocking.
            let n = unsafe { libc::read(0, buf.as_mut_ptr().cast(), buf.len()) };
            if n <= 0 {
                break;
            }
            for key in parse_keys(&buf[..n as usize]) {
                self.pad.press(key, now_us, out);
            }
        }
        self.pad.tick(now_us, out);
    }

    fn describe(&self) -> String {
        "keyboard (terminal)".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_letters_space_and_arrows() {
        assert_eq!(
            parse_keys(b"wA \x1b[A\x1b[D\x01"),
            [
                Key::Char('w'),
                Key::Char('a'),
                Key::Char(' '),
                Key::Up,
                Key::Left
            ]
        );
    }

    #[test]
    fn a_held_key_deflects_the_stick_until_its_repeats_stop() {
        let mut pad = KeyPad::new();
        let mut ev = Vec::new();
        pad.press(Key::Up, 0, &mut ev);
        assert_eq!(
            ev,
            [PadEvent::Axis {
                axis: Axis::LeftStickY,
                value: 1.0
            }]
        );
        ev.clear();
        // The first repeat comes after the usual 0.5 s delay: still deflected.
        pad.tick(500_000, &mut ev);
        assert!(ev.is_empty());
        pad.press(Key::Up, 500_000, &mut ev);
        ev.clear();
        pad.tick(1_000_000, &mut ev);
        assert!(ev.is_empty());
        pad.tick(1_050_000, &mut ev);
        assert_eq!(
            ev,
            [PadEvent::Axis {
                axis: Axis::LeftStickY,
                value: 0.0
            }]
        );
    }

    #[test]
    fn space_toggles_the_deadman_and_a_letter_is_one_press() {
        let mut pad = KeyPad::new();
        let mut ev = Vec::new();
        pad.press(Key::Char(' '), 0, &mut ev);
        assert!(pad.deadman());
        pad.press(Key::Char('e'), 0, &mut ev);
        pad.press(Key::Char('e'), 30_000, &mut ev); // a repeat while pressed
        pad.tick(100_000, &mut ev);
        pad.press(Key::Char(' '), 200_000, &mut ev);
        assert_eq!(
            ev,
            [
                PadEvent::Button {
                    button: Button::RightTrigger,
                    pressed: true
                },
                PadEvent::Button {
                    button: Button::South,
                    pressed: true
                },
                PadEvent::Button {
                    button: Button::South,
                    pressed: false
                },
                PadEvent::Button {
                    button: Button::RightTrigger,
                    pressed: false
                },
            ]
        );
        assert!(!pad.deadman());
    }

    #[test]
    fn keys_drive_the_teaching_through_the_default_mapping() {
        use crate::core::{TeachCommand, TeacherCore, TeleopTiming};
        let mut core = TeacherCore::new(crate::Mapping::default(), TeleopTiming::default());
        let mut pad = KeyPad::new();
        let mut ev = vec![PadEvent::Connected];
        pad.press(Key::Char(' '), 0, &mut ev);
        pad.press(Key::Char('a'), 0, &mut ev);
        pad.press(Key::Char('b'), 0, &mut ev);
        let t = core.step(0, &ev).unwrap();
        assert!(t.deadman);
        assert_eq!(t.attractor_correction, [0.0, 1.0, 0.0], "a: +y");
        assert_eq!(t.command, TeachCommand::RecordStart);
    }
}
