//! The Franka driver shim: safety envelope, Ruckig setpoints, robot backends (simulator, franka-rs) and its LCM node.
