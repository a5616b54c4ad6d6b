//! The joystick teacher.
