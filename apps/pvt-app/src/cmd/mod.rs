//! One module per subcommand: `Args` (clap) and `run(args) -> anyhow::Result<()>`.

pub mod calibrate;
pub mod compare;
pub mod convert;
pub mod demo;
pub mod inspect;
pub mod live;
pub mod monitor;
pub mod propagate;
pub mod satpos;
pub mod simulate;
pub mod solve;
pub mod solve_plots;
pub mod validate;
