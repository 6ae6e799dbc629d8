//! The `pingpong` harness: configuration, the closed-loop trial (`trial`), batches and their
//! outputs. The binary (`src/main.rs`) is a thin CLI over this library.

// `!(x >= lo)` is this code's way to refuse NaN together with an out-of-range value.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod batch;
pub mod body;
pub mod config;
pub mod evaluation;
pub mod export;
pub mod output;
pub mod records;
#[cfg(feature = "rerun")]
pub mod replay;
pub mod reproduce;
pub mod rollout;
pub mod stats;
pub mod sweep;
pub mod trajectory;
pub mod trial;
