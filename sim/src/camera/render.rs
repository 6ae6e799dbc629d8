//! Rendering: the static image (rendered once), the moving objects' views at each render
//! instant, the step planner that chooses those instants, and the row tiles that render a
//! call's segments over their footprints, handing each pixel its input's intensities and
//! times.

mod image;
mod steps;
mod tile;
mod view;

pub use image::StaticImage;
pub(super) use steps::{Probe, render_instants_us, stretch_ends};
#[cfg(test)]
pub(super) use steps::{Steps, grid_step_us, ladder_step_us};
pub(super) use tile::{Call, LOGO_MARGIN_PX, Pass, Tile};
#[cfg(test)]
pub(super) use view::{BAT_MARGIN_PX, DISK_MARGIN_PX, Layer};
pub(super) use view::{Objects, View};
