//! The shared positioning run behind `solve`, `compare`, `monitor` and `demo`: load navigation,
//! open observations, build the engine, stream epochs, collect one row per epoch.

mod config;
mod epochs;
mod files;
mod load;
mod missing;
mod navigation;
mod options;
mod stream;

pub use config::*;
pub use epochs::*;
pub use files::*;
pub use load::*;
pub use missing::*;
pub use navigation::*;
pub use options::*;
pub use stream::*;
