//! The moving objects' image geometry, in pixels: the ball's disk and the exact area it covers
//! of each pixel, an arm link's tapered capsule, and a render segment's footprint (the pixels
//! whose input may change over it, as row spans). No pixel state and no intensities here.

mod capsule;
mod coverage;
mod footprint;

pub(super) use capsule::TaperedCapsule;
#[cfg(test)]
pub(super) use coverage::pixel_coverage;
pub(super) use coverage::{ChordMemo, Disk, pixel_coverage_memo};
pub(super) use footprint::{Footprint, Rows, Span, polygon_band_centres, polygon_distance};
