//! Figures as SVG, written by hand: plotting crates draw neither hatched regions nor contours,
//! and the figures need nothing else. Pure string building; the CLI writes the file.

mod identify;
pub mod limit_cycle;
mod stability;
mod svg;
mod uncertainty;

pub use identify::identify_svg;
pub use stability::{GearLine, stability_map_svg};
pub use svg::{Axes, Svg, nice_ticks};
pub use uncertainty::uncertainty_svg;
