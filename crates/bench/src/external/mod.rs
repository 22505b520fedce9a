//! Driving someone else's simulator: the [`Driver`] runs point's own stack
//! (interpretation, checked schedule, the schedule interpreter over the
//! five planners, the safety layer and the LQR tracker) on observations an
//! external simulator describes ([`observation`]), and answers each tick
//! with an acceleration and a steering angle.
//!
//! The wheel's `point_bench.Driver` and its highway-env adapter are thin
//! wrappers over this module; nothing here knows about Python.

mod driver;
pub mod observation;

pub use driver::{Control, Driver, DriverConfig, DriverError, DriverTick};
pub use observation::{ExternalObservation, ObservationError};
