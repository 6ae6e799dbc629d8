//! The `pingpong` harness: configuration, the closed-loop trial scheduler, batches and their
//! outputs. The binary (`src/main.rs`) is a thin CLI over this library.

pub mod batch;
pub mod config;
pub mod evaluation;
pub mod export;
#[cfg(feature = "rerun")]
pub mod replay;
pub mod records;
pub mod reproduce;
pub mod rig;
pub mod rollout;
pub mod scene;
pub mod scheduler;
pub mod stats;
pub mod sweep;
pub mod trajectory;
