//! The scripted source: timed pad inputs from a file, for tests and headless runs.
//!
//! Times are seconds since the source's first poll; events must come in time order. The pad
//! reads as connected from the start (send `connected = false` to simulate a lost pad).
//!
//! TOML (`*.toml`): one `[[event]]` table per input, with `t` and exactly one of
//!
//! ```toml
//! [[event]]
//! t = 0.5
//! button = "right_trigger"   # a button and its new state
//! pressed = true
//!
//! [[event]]
//! t = 1.0
//! axis = "left_stick_y"      # a stick in [-1, 1] or a trigger in [0, 1]
//! value = 0.6
//!
//! [[event]]
//! t = 2.0
//! tap = "south"              # press, and release `tap_s` later (default 0.05 s)
//!
//! [[event]]
//! t = 3.0
//! connected = false          # the pad goes away (true: it comes back)
//! ```
//!
//! CSV (`*.csv`): `t,kind,control,value` per line, `#` starts a comment, an optional header
//! line `t,kind,control,value`; kinds `button` (value 1/0, true/false, pressed/released),
//! `axis` (value a number), `tap` (value: optional hold in seconds), `connect`, `disconnect`.
//!
//! Errors name the file, the line and the field.

use crate::events::{Axis, Button, PadEvent};
use crate::source::GamepadSource;
use serde::Deserialize;
use std::path::Path;

const DEFAULT_TAP_S: f64 = 0.05;

/// A script that could not be read; the message is `file:line: field `f`: what`.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("{file}: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}: {message}")]
    Syntax {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}:{line}: field `{field}`: {message}")]
    Field {
        file: String,
        line: usize,
        field: &'static str,
        message: String,
    },
    #[error("{file}: unknown script format (expected .toml or .csv)")]
    Format { file: String },
}

/// One timed input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedEvent {
    pub t_us: i64,
    pub event: PadEvent,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlScript {
    #[serde(default)]
    event: Vec<toml::Spanned<TomlEvent>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlEvent {
    t: f64,
    button: Option<String>,
    pressed: Option<bool>,
    axis: Option<String>,
    value: Option<f64>,
    tap: Option<String>,
    tap_s: Option<f64>,
    connected: Option<bool>,
}

/// Parse a script; `file` names it in errors. The format follows the extension.
pub fn parse_script(text: &str, file: &str) -> Result<Vec<TimedEvent>, ScriptError> {
    if file.ends_with(".toml") {
        parse_toml(text, file)
    } else if file.ends_with(".csv") {
        parse_csv(text, file)
    } else {
        Err(ScriptError::Format { file: file.into() })
    }
}

/// The largest pad script read, bytes (an hour of events at 100 Hz is a few MB).
pub const MAX_SCRIPT_BYTES: u64 = 16 << 20;

pub fn load_script(path: &Path) -> Result<Vec<TimedEvent>, ScriptError> {
    let file = path.display().to_string();
    let text = fluentpick_config::read_text_limited(path, MAX_SCRIPT_BYTES).map_err(|source| {
        ScriptError::Read {
            file: file.clone(),
            source,
        }
    })?;
    parse_script(&text, &file)
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

fn seconds(t: f64, file: &str, line: usize, field: &'static str) -> Result<i64, ScriptError> {
    if !(t.is_finite() && (0.0..1e6).contains(&t)) {
        return Err(ScriptError::Field {
            file: file.into(),
            line,
            field,
            message: format!("{t} is not a time in seconds >= 0"),
        });
    }
    Ok((t * 1e6).round() as i64)
}

fn parse_toml(text: &str, file: &str) -> Result<Vec<TimedEvent>, ScriptError> {
    let script: TomlScript = toml::from_str(text).map_err(|e| ScriptError::Syntax {
        file: file.into(),
        line: e.span().map_or(0, |s| line_of(text, s.start)),
        message: e.message().to_string(),
    })?;
    let mut out = Vec::new();
    let mut last_t = 0;
    for spanned in &script.event {
        let line = line_of(text, spanned.span().start);
        let e = spanned.get_ref();
        let field_err = |field: &'static str, message: String| ScriptError::Field {
            file: file.into(),
            line,
            field,
            message,
        };
        let t_us = seconds(e.t, file, line, "t")?;
        if t_us < last_t {
            return Err(field_err(
                "t",
                format!("{} s is before the previous event", e.t),
            ));
        }
        last_t = t_us;
        let kinds = [
            e.button.is_some(),
            e.axis.is_some(),
            e.tap.is_some(),
            e.connected.is_some(),
        ];
        if kinds.iter().filter(|k| **k).count() != 1 {
            return Err(field_err(
                "button",
                "an event needs exactly one of `button`, `axis`, `tap`, `connected`".into(),
            ));
        }
        let stray = |present: bool, field: &'static str, owner: &str| {
            if present {
                Err(field_err(field, format!("only allowed with `{owner}`")))
            } else {
                Ok(())
            }
        };
        stray(
            e.pressed.is_some() && e.button.is_none(),
            "pressed",
            "button",
        )?;
        stray(e.value.is_some() && e.axis.is_none(), "value", "axis")?;
        stray(e.tap_s.is_some() && e.tap.is_none(), "tap_s", "tap")?;
        if let Some(name) = &e.button {
            let button = Button::parse(name).map_err(|m| field_err("button", m))?;
            let pressed = e
                .pressed
                .ok_or_else(|| field_err("pressed", "missing (true or false)".into()))?;
            out.push(TimedEvent {
                t_us,
                event: PadEvent::Button { button, pressed },
            });
        } else if let Some(name) = &e.axis {
            let axis = Axis::parse(name).map_err(|m| field_err("axis", m))?;
            let value = e
                .value
                .ok_or_else(|| field_err("value", "missing (a number)".into()))?;
            out.push(TimedEvent {
                t_us,
                event: axis_event(axis, value).map_err(|m| field_err("value", m))?,
            });
        } else if let Some(name) = &e.tap {
            let button = Button::parse(name).map_err(|m| field_err("tap", m))?;
            let hold_us = seconds(e.tap_s.unwrap_or(DEFAULT_TAP_S), file, line, "tap_s")?;
            push_tap(&mut out, t_us, hold_us, button);
        } else if let Some(connected) = e.connected {
            let event = if connected {
                PadEvent::Connected
            } else {
                PadEvent::Disconnected
            };
            out.push(TimedEvent { t_us, event });
        }
    }
    out.sort_by_key(|e| e.t_us); // taps put their release later; the sort is stable
    Ok(out)
}

fn axis_event(axis: Axis, value: f64) -> Result<PadEvent, String> {
    let range = if axis.is_trigger() {
        0.0..=1.0
    } else {
        -1.0..=1.0
    };
    if !range.contains(&value) {
        return Err(format!("{value} is outside {range:?} for {axis}"));
    }
    Ok(PadEvent::Axis { axis, value })
}

fn push_tap(out: &mut Vec<TimedEvent>, t_us: i64, hold_us: i64, button: Button) {
    out.push(TimedEvent {
        t_us,
        event: PadEvent::Button {
            button,
            pressed: true,
        },
    });
    out.push(TimedEvent {
        t_us: t_us + hold_us.max(1),
        event: PadEvent::Button {
            button,
            pressed: false,
        },
    });
}

fn parse_csv(text: &str, file: &str) -> Result<Vec<TimedEvent>, ScriptError> {
    let mut out = Vec::new();
    let mut last_t = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty()
            || (out.is_empty() && content.replace(' ', "") == "t,kind,control,value")
        {
            continue;
        }
        let field_err = |field: &'static str, message: String| ScriptError::Field {
            file: file.into(),
            line,
            field,
            message,
        };
        let cols: Vec<&str> = content.split(',').map(str::trim).collect();
        if cols.len() < 2 || cols.len() > 4 {
            return Err(ScriptError::Syntax {
                file: file.into(),
                line,
                message: format!("expected `t,kind,control,value`, got {} fields", cols.len()),
            });
        }
        let col = |k: usize| cols.get(k).copied().unwrap_or("");
        let t: f64 = col(0)
            .parse()
            .map_err(|_| field_err("t", format!("{:?} is not a number", col(0))))?;
        let t_us = seconds(t, file, line, "t")?;
        if t_us < last_t {
            return Err(field_err(
                "t",
                format!("{t} s is before the previous event"),
            ));
        }
        last_t = t_us;
        match col(1) {
            "button" => {
                let button = Button::parse(col(2)).map_err(|m| field_err("control", m))?;
                let pressed = match col(3).to_ascii_lowercase().as_str() {
                    "1" | "true" | "pressed" | "press" => true,
                    "0" | "false" | "released" | "release" => false,
                    other => {
                        return Err(field_err(
                            "value",
                            format!("{other:?} is not 1/0, true/false, pressed/released"),
                        ));
                    }
                };
                out.push(TimedEvent {
                    t_us,
                    event: PadEvent::Button { button, pressed },
                });
            }
            "axis" => {
                let axis = Axis::parse(col(2)).map_err(|m| field_err("control", m))?;
                let value: f64 = col(3)
                    .parse()
                    .map_err(|_| field_err("value", format!("{:?} is not a number", col(3))))?;
                out.push(TimedEvent {
                    t_us,
                    event: axis_event(axis, value).map_err(|m| field_err("value", m))?,
                });
            }
            "tap" => {
                let button = Button::parse(col(2)).map_err(|m| field_err("control", m))?;
                let hold: f64 = if col(3).is_empty() {
                    DEFAULT_TAP_S
                } else {
                    col(3)
                        .parse()
                        .map_err(|_| field_err("value", format!("{:?} is not seconds", col(3))))?
                };
                push_tap(&mut out, t_us, seconds(hold, file, line, "value")?, button);
            }
            "connect" => out.push(TimedEvent {
                t_us,
                event: PadEvent::Connected,
            }),
            "disconnect" => out.push(TimedEvent {
                t_us,
                event: PadEvent::Disconnected,
            }),
            other => {
                return Err(field_err(
                    "kind",
                    format!("{other:?} is not one of button, axis, tap, connect, disconnect"),
                ));
            }
        }
    }
    out.sort_by_key(|e| e.t_us);
    Ok(out)
}

/// Plays a parsed script against the poll clock.
#[derive(Debug, Clone)]
pub struct ScriptSource {
    name: String,
    events: Vec<TimedEvent>,
    next: usize,
    origin_us: Option<i64>,
}

impl ScriptSource {
    pub fn new(name: impl Into<String>, events: Vec<TimedEvent>) -> Self {
        Self {
            name: name.into(),
            events,
            next: 0,
            origin_us: None,
        }
    }

    pub fn load(path: &Path) -> Result<Self, ScriptError> {
        Ok(Self::new(path.display().to_string(), load_script(path)?))
    }

    /// Whether every event has been delivered.
    pub fn finished(&self) -> bool {
        self.next >= self.events.len()
    }
}

impl GamepadSource for ScriptSource {
    fn poll(&mut self, now_us: i64, out: &mut Vec<PadEvent>) {
        let origin = *self.origin_us.get_or_insert_with(|| {
            out.push(PadEvent::Connected);
            now_us
        });
        while let Some(e) = self
            .events
            .get(self.next)
            .filter(|e| origin + e.t_us <= now_us)
        {
            out.push(e.event);
            self.next += 1;
        }
    }

    fn describe(&self) -> String {
        format!("script: {}", self.name)
    }
}

#[cfg(test)]
#[path = "script_tests.rs"]
mod tests;
