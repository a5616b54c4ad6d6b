//! fluentpick in Foxglove (or its open fork Lichtblick): LCM logs as MCAP files
//! ([`mcap_export`]), the live bus over Foxglove's WebSocket protocol ([`bridge`]), and the 3D
//! scene derived from both ([`scene`]).
//!
//! Every LCM message travels as JSON with the JSON Schema the code generator derives from its
//! `.lcm` definition ([`json`]); the scene uses Foxglove's well-known schemas
//! (`foxglove.FrameTransform`, `foxglove.SceneUpdate`, `foxglove.PosesInFrame`), whose JSON
//! Schemas are kept in `schemas/` as foxglove-sdk publishes them.

pub mod bridge;
pub mod json;
pub mod mcap_export;
pub mod scene;

pub use json::{JsonConverter, JsonError, JsonMessage};
pub use mcap_export::{ExportError, ExportOptions, ExportSummary, PolicyUpdate, export};
pub use scene::{Scene, SceneChannels, SceneMessage, SceneSchema};
