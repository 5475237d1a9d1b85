//! One file per subcommand: its clap arguments and its handler. `fuse`, `simulate` and the
//! calibration's log input are the library's (`cdpm_log`), re-exported here.

pub mod calibrate;
pub use cdpm_log::calibrate_input;
pub mod calibrate_reference;
pub mod demo;
pub use cdpm_log::{fuse, fuse_summary};
pub mod info;
pub mod live;
pub mod regions;
pub mod reproduce;
pub use cdpm_log::simulate;
