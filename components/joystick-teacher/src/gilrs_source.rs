//! Real gamepads through gilrs (feature `gamepad`). gilrs runs on its own thread and its events
//! are adapted there into the crate's [`PadEvent`]s; `poll` only drains a channel.

use crate::events::{Axis, Button, PadEvent};
use crate::source::GamepadSource;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::thread::JoinHandle;
use std::time::Duration;

/// gilrs on a background thread. The first connected pad is used; a pad that disconnects is
/// reported as [`PadEvent::Disconnected`] (a released dead-man) and the next one to connect
/// takes over.
#[derive(Debug)]
pub struct GilrsSource {
    rx: mpsc::Receiver<PadEvent>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    name: Arc<std::sync::Mutex<String>>,
}

impl GilrsSource {
    /// Starts the gilrs thread. With no pad this succeeds and reads as disconnected.
    pub fn start() -> std::io::Result<Self> {
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let name = Arc::new(std::sync::Mutex::new(String::from("gilrs: no pad")));
        let (stop2, name2) = (stop.clone(), name.clone());
        let thread = std::thread::Builder::new()
            .name("gilrs".into())
            .spawn(move || run(tx, stop2, name2))?;
        Ok(Self {
            rx,
            stop,
            thread: Some(thread),
            name,
        })
    }
}

impl Drop for GilrsSource {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl GamepadSource for GilrsSource {
    fn poll(&mut self, _now_us: i64, out: &mut Vec<PadEvent>) {
        out.extend(self.rx.try_iter());
    }

    fn describe(&self) -> String {
        self.name.lock().map(|n| n.clone()).unwrap_or_default()
    }
}

fn run(tx: mpsc::Sender<PadEvent>, stop: Arc<AtomicBool>, name: Arc<std::sync::Mutex<String>>) {
    let mut gilrs = match gilrs::Gilrs::new() {
        Ok(g) => g,
        Err(gilrs::Error::NotImplemented(g)) => {
            tracing::warn!("gilrs has no backend on this platform: no gamepad");
            g
        }
        Err(e) => {
            tracing::error!(error = %e, "gilrs failed to start: no gamepad");
            return;
        }
    };
    let set_name = |s: String| {
        if let Ok(mut n) = name.lock() {
            *n = s;
        }
    };
    let mut active = gilrs
        .gamepads()
        .find(|(_, g)| g.is_connected())
        .map(|(id, g)| {
            tracing::info!(pad = g.name(), "gamepad connected");
            set_name(format!("gilrs: {}", g.name()));
            id
        });
    if active.is_some() && tx.send(PadEvent::Connected).is_err() {
        return;
    }
    if active.is_none() {
        tracing::warn!("no gamepad connected: the dead-man reads released");
    }
    while !stop.load(Ordering::Relaxed) {
        while let Some(gilrs::Event { id, event, .. }) = gilrs.next_event() {
            let ev = match event {
                gilrs::EventType::Connected if active.is_none() => {
                    active = Some(id);
                    let pad = gilrs.gamepad(id);
                    tracing::info!(pad = pad.name(), "gamepad connected");
                    set_name(format!("gilrs: {}", pad.name()));
                    Some(PadEvent::Connected)
                }
                gilrs::EventType::Disconnected if active == Some(id) => {
                    active = None;
                    tracing::warn!("gamepad disconnected: the dead-man reads released");
                    set_name("gilrs: no pad".into());
                    Some(PadEvent::Disconnected)
                }
                _ if active != Some(id) => None,
                other => adapt(other),
            };
            if let Some(ev) = ev {
                if tx.send(ev).is_err() {
                    return; // the source was dropped
                }
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// gilrs event -> the crate's event. gilrs names the bumpers LeftTrigger/RightTrigger and the
/// analog triggers LeftTrigger2/RightTrigger2.
fn adapt(event: gilrs::EventType) -> Option<PadEvent> {
    use gilrs::EventType as E;
    match event {
        E::ButtonPressed(b, _) => adapt_button(b, true),
        E::ButtonReleased(b, _) => adapt_button(b, false),
        E::ButtonChanged(b, v, _) => adapt_trigger(b, v),
        E::AxisChanged(a, v, _) => adapt_axis(a, v),
        _ => None,
    }
}

fn adapt_button(b: gilrs::Button, pressed: bool) -> Option<PadEvent> {
    button(b).map(|button| PadEvent::Button { button, pressed })
}

fn adapt_trigger(b: gilrs::Button, v: f32) -> Option<PadEvent> {
    let axis = match b {
        gilrs::Button::LeftTrigger2 => Axis::LeftTrigger,
        gilrs::Button::RightTrigger2 => Axis::RightTrigger,
        _ => return None,
    };
    Some(PadEvent::Axis {
        axis,
        value: f64::from(v),
    })
}

fn adapt_axis(a: gilrs::Axis, v: f32) -> Option<PadEvent> {
    let axis = match a {
        gilrs::Axis::LeftStickX => Axis::LeftStickX,
        gilrs::Axis::LeftStickY => Axis::LeftStickY,
        gilrs::Axis::RightStickX => Axis::RightStickX,
        gilrs::Axis::RightStickY => Axis::RightStickY,
        _ => return None,
    };
    Some(PadEvent::Axis {
        axis,
        value: f64::from(v),
    })
}

fn button(b: gilrs::Button) -> Option<Button> {
    use gilrs::Button as G;
    Some(match b {
        G::South => Button::South,
        G::East => Button::East,
        G::North => Button::North,
        G::West => Button::West,
        G::LeftTrigger => Button::LeftBumper,
        G::RightTrigger => Button::RightBumper,
        G::LeftTrigger2 => Button::LeftTrigger,
        G::RightTrigger2 => Button::RightTrigger,
        G::Select => Button::Select,
        G::Start => Button::Start,
        G::Mode => Button::Mode,
        G::LeftThumb => Button::LeftThumb,
        G::RightThumb => Button::RightThumb,
        G::DPadUp => Button::DpadUp,
        G::DPadDown => Button::DpadDown,
        G::DPadLeft => Button::DpadLeft,
        G::DPadRight => Button::DpadRight,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adapts_bumpers_triggers_and_sticks() {
        assert_eq!(
            adapt_button(gilrs::Button::LeftTrigger, true),
            Some(PadEvent::Button {
                button: Button::LeftBumper,
                pressed: true
            })
        );
        assert_eq!(
            adapt_button(gilrs::Button::RightTrigger2, false),
            Some(PadEvent::Button {
                button: Button::RightTrigger,
                pressed: false
            })
        );
        assert_eq!(
            adapt_trigger(gilrs::Button::RightTrigger2, 0.75),
            Some(PadEvent::Axis {
                axis: Axis::RightTrigger,
                value: 0.75
            })
        );
        assert_eq!(adapt_trigger(gilrs::Button::South, 1.0), None);
        assert_eq!(
            adapt_axis(gilrs::Axis::RightStickY, -0.5),
            Some(PadEvent::Axis {
                axis: Axis::RightStickY,
                value: -0.5
            })
        );
        assert_eq!(adapt_axis(gilrs::Axis::DPadX, 1.0), None);
        assert_eq!(adapt_button(gilrs::Button::Unknown, true), None);
    }

    #[test]
    fn starts_without_a_pad() {
        // No pad on a build machine: the source starts, reports no pad and no input (so the
        // teacher reads a released dead-man), and stops cleanly when dropped.
        let mut src = GilrsSource::start().expect("thread starts");
        let mut out = Vec::new();
        std::thread::sleep(Duration::from_millis(50));
        src.poll(0, &mut out);
        assert!(out.is_empty(), "events without a pad: {out:?}");
        assert_eq!(src.describe(), "gilrs: no pad");
        drop(src);
    }
}
