//! The end-to-end pipeline of the engine, from files to results: open the inputs (RINEX, CRINEX,
//! compressed, RTCM 3 streams), merge the navigation, build the engine from the options, stream
//! epochs through it, run batches of jobs, and gather the summaries as data.
//!
//! The CLI (`pvt-app`), the tests and the Python package call it. It reads and writes files; the
//! numerical crates below it (`pvt`, `smooth`, `stochastic`) do not.

pub mod alarms;
pub mod argv;
pub mod batch;
pub mod calibrate;
pub mod compare;
pub mod convert;
pub mod inspect;
pub mod live;
pub mod monitor;
pub mod output;
pub mod pos;
pub mod residual_rows;
pub mod rows;
pub mod rtcm_input;
pub mod run;
pub mod sis_report;
pub mod solve;
pub mod source;
pub mod spill;
pub mod stats;
pub mod summary;
pub mod truth;
pub mod validate;
