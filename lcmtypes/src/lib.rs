//! fluentpick message types (generated).
