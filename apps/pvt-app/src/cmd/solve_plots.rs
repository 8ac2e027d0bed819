//! The plots of `solve`: `report::solve`'s (errors and protection levels of a run, its
//! Stanford-ESA diagrams and horizontal scatter, a batch's per-station-day summary).

pub use ::report::solve::{batch_plot, plots, pooled_stanford, stanford_pair};
