//! The crate's own gamepad events: every source (gilrs, script, memory) speaks these.

use std::fmt;

/// Buttons, named by position (Xbox/F710 layout: A = south, B = east, X = west, Y = north).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Button {
    South,
    East,
    North,
    West,
    LeftBumper,
    RightBumper,
    LeftTrigger,
    RightTrigger,
    Select,
    Start,
    Mode,
    LeftThumb,
    RightThumb,
    DpadUp,
    DpadDown,
    DpadLeft,
    DpadRight,
}

/// Analog axes. Sticks in [−1, 1] (x positive right, y positive up); triggers in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    LeftStickX,
    LeftStickY,
    RightStickX,
    RightStickY,
    LeftTrigger,
    RightTrigger,
}

/// One input event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PadEvent {
    Connected,
    /// The pad went away: everything counts as released, including the dead-man.
    Disconnected,
    Button {
        button: Button,
        pressed: bool,
    },
    Axis {
        axis: Axis,
        value: f64,
    },
}

const BUTTONS: [(Button, &str); 17] = [
    (Button::South, "south"),
    (Button::East, "east"),
    (Button::North, "north"),
    (Button::West, "west"),
    (Button::LeftBumper, "left_bumper"),
    (Button::RightBumper, "right_bumper"),
    (Button::LeftTrigger, "left_trigger"),
    (Button::RightTrigger, "right_trigger"),
    (Button::Select, "select"),
    (Button::Start, "start"),
    (Button::Mode, "mode"),
    (Button::LeftThumb, "left_thumb"),
    (Button::RightThumb, "right_thumb"),
    (Button::DpadUp, "dpad_up"),
    (Button::DpadDown, "dpad_down"),
    (Button::DpadLeft, "dpad_left"),
    (Button::DpadRight, "dpad_right"),
];

/// The F710's printed labels, accepted as aliases.
const BUTTON_ALIASES: [(&str, Button); 6] = [
    ("a", Button::South),
    ("b", Button::East),
    ("x", Button::West),
    ("y", Button::North),
    ("back", Button::Select),
    ("logitech", Button::Mode),
];

const AXES: [(Axis, &str); 6] = [
    (Axis::LeftStickX, "left_stick_x"),
    (Axis::LeftStickY, "left_stick_y"),
    (Axis::RightStickX, "right_stick_x"),
    (Axis::RightStickY, "right_stick_y"),
    (Axis::LeftTrigger, "left_trigger"),
    (Axis::RightTrigger, "right_trigger"),
];

impl Button {
    pub const ALL: [Button; 17] = {
        let mut all = [Button::South; 17];
        let mut i = 0;
        while i < 17 {
            all[i] = BUTTONS[i].0;
            i += 1;
        }
        all
    };

    pub fn name(self) -> &'static str {
        BUTTONS[self.index()].1
    }

    pub fn index(self) -> usize {
        self as usize
    }

    /// Parse a name (`south`, `dpad_up`, …) or an F710 label (`a`, `b`, `x`, `y`, `back`).
    pub fn parse(name: &str) -> Result<Button, String> {
        let lower = name.trim().to_ascii_lowercase();
        BUTTONS
            .iter()
            .find(|(_, n)| *n == lower)
            .map(|(b, _)| *b)
            .or_else(|| {
                BUTTON_ALIASES
                    .iter()
                    .find(|(n, _)| *n == lower)
                    .map(|(_, b)| *b)
            })
            .ok_or_else(|| {
                let known: Vec<&str> = BUTTONS.iter().map(|(_, n)| *n).collect();
                format!("unknown button {name:?} (known: {})", known.join(", "))
            })
    }
}

impl Axis {
    pub fn name(self) -> &'static str {
        AXES[self.index()].1
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn parse(name: &str) -> Result<Axis, String> {
        let lower = name.trim().to_ascii_lowercase();
        AXES.iter()
            .find(|(_, n)| *n == lower)
            .map(|(a, _)| *a)
            .ok_or_else(|| {
                let known: Vec<&str> = AXES.iter().map(|(_, n)| *n).collect();
                format!("unknown axis {name:?} (known: {})", known.join(", "))
            })
    }

    /// Triggers rest at 0 and read [0, 1]; sticks read [−1, 1].
    pub fn is_trigger(self) -> bool {
        matches!(self, Axis::LeftTrigger | Axis::RightTrigger)
    }

    /// The button that shares this control (the triggers), if any.
    pub fn button(self) -> Option<Button> {
        match self {
            Axis::LeftTrigger => Some(Button::LeftTrigger),
            Axis::RightTrigger => Some(Button::RightTrigger),
            _ => None,
        }
    }
}

impl fmt::Display for Button {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Serde via the names above, so mapping files say `execute = "south"`.
mod serde_impls {
    use super::{Axis, Button};
    use serde::{Deserialize, Deserializer, Serialize, Serializer, de::Error};

    impl Serialize for Button {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_str(self.name())
        }
    }
    impl<'de> Deserialize<'de> for Button {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let s = String::deserialize(d)?;
            Button::parse(&s).map_err(D::Error::custom)
        }
    }
    impl Serialize for Axis {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_str(self.name())
        }
    }
    impl<'de> Deserialize<'de> for Axis {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let s = String::deserialize(d)?;
            Axis::parse(&s).map_err(D::Error::custom)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_match() {
        for (i, b) in Button::ALL.iter().enumerate() {
            assert_eq!(b.index(), i);
            assert_eq!(Button::parse(b.name()), Ok(*b));
        }
        for (a, n) in AXES {
            assert_eq!(Axis::parse(n), Ok(a));
            assert_eq!(a.name(), n);
        }
        assert_eq!(Button::parse("A"), Ok(Button::South));
        assert_eq!(Button::parse("y"), Ok(Button::North));
        assert!(Button::parse("turbo").unwrap_err().contains("known: south"));
        assert!(Axis::parse("dpad_x").is_err());
    }
}
