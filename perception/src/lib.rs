//! Event-based perception under STARE (stream-based latency-aware evaluation).
//!
//! Events and their storage, trackers on windows of events, latency models, the STARE
//! continuous-sampling runner and stereo triangulation. This crate depends on no other member
//! of the workspace, so it can run on recorded datasets as well as in the closed loop.

pub mod asynchronous;
pub mod dataset;
pub mod enhancements;
pub mod external;
pub mod formats;
pub mod latency;
pub mod metrics;
pub mod motion;
pub mod representation;
pub mod runner;
pub mod self_filter;
pub mod stare;
pub mod stream;
pub mod synthetic;
pub mod tracker;
pub mod tracker_kind;
pub mod trackers;
pub mod triangulation;

pub use latency::{Latency, LatencyError, LatencyModel};
pub use self_filter::{BodyPart, SelfFilter, Silhouette};
pub use stream::{EventStream, StreamError};
pub use tracker::{CentroidConfig, CentroidTracker, Fault, SensorSize, TrackEvents, Tracker, Window};
pub use tracker_kind::{TrackerKind, UnknownTracker};
pub use triangulation::{Triangulated, triangulate};
pub use vocabulary::{BBox, Estimate, Event, Pinhole};
