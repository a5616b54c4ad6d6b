//! Gamepad sources: anything that yields [`PadEvent`]s. The node polls one on every step.

use crate::events::PadEvent;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// A source of pad events. `poll` appends what happened up to `now_us` and never blocks.
pub trait GamepadSource: Send {
    fn poll(&mut self, now_us: i64, out: &mut Vec<PadEvent>);
    /// A short description for logs ("gilrs: Logitech F710", "script: teach.toml").
    fn describe(&self) -> String;
}

/// An in-memory source for tests: events pushed through its [`MemoryHandle`] come out on the
/// next poll, in order.
#[derive(Debug, Default)]
pub struct MemorySource {
    queue: Arc<Mutex<VecDeque<PadEvent>>>,
}

/// The pushing end of a [`MemorySource`]; cheap to clone, usable from any thread.
#[derive(Debug, Clone, Default)]
pub struct MemoryHandle {
    queue: Arc<Mutex<VecDeque<PadEvent>>>,
}

impl MemorySource {
    pub fn new() -> (Self, MemoryHandle) {
        let queue = Arc::new(Mutex::new(VecDeque::new()));
        (
            Self {
                queue: queue.clone(),
            },
            MemoryHandle { queue },
        )
    }
}

impl MemoryHandle {
    pub fn push(&self, ev: PadEvent) {
        self.queue
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push_back(ev);
    }
}

impl GamepadSource for MemorySource {
    fn poll(&mut self, _now_us: i64, out: &mut Vec<PadEvent>) {
        out.extend(
            self.queue
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .drain(..),
        );
    }

    fn describe(&self) -> String {
        "memory".into()
    }
}

/// No pad at all: reads as disconnected (a released dead-man) forever.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoSource;

impl GamepadSource for NoSource {
    fn poll(&mut self, _now_us: i64, _out: &mut Vec<PadEvent>) {}

    fn describe(&self) -> String {
        "none".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::Button;

    #[test]
    fn memory_source_delivers_in_order_once() {
        let (mut src, handle) = MemorySource::new();
        let h2 = handle.clone();
        handle.push(PadEvent::Connected);
        std::thread::spawn(move || {
            h2.push(PadEvent::Button {
                button: Button::South,
                pressed: true,
            })
        })
        .join()
        .unwrap();
        let mut out = Vec::new();
        src.poll(0, &mut out);
        assert_eq!(
            out,
            vec![
                PadEvent::Connected,
                PadEvent::Button {
                    button: Button::South,
                    pressed: true
                }
            ]
        );
        out.clear();
        src.poll(1, &mut out);
        assert!(out.is_empty());
    }
}
