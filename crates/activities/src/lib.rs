//! The activities of Interactive Dynamics.
pub mod units;
