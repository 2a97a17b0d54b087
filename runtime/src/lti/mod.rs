//! Continuous-time state-space systems with named signals: the type every other module
//! of the runtime consumes and produces.

mod state_space;

pub use state_space::StateSpace;
