//! marta's recordings. What the actors exchange (frames, maps, the winner, the head's
//! transforms, the scene and the agent's steps) becomes MCAP files in Foxglove's
//! protobuf schemas, one file per recorded episode, and the same channels can be
//! served live over the Foxglove WebSocket protocol. [`reader`] reads them back.
//!
//! Only this crate knows foxglove, mcap and prost.

mod bounds;
pub mod channels;
pub mod proto;
pub mod reader;
pub mod settings;
pub mod writer;

pub use channels::{FrameData, SceneStatics, SimClock, StepData};
pub use reader::{ReadError, RecordedStep, Recording};
pub use settings::{Compression, Episodes, RecordSettings, SettingsError};
pub use writer::{EpisodeMeta, RecordError, Recorder, RecorderSpec, RecorderStats};
