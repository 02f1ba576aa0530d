//! # dynlab-analysis: from measurements to answers with honest uncertainties
//!
//! The experiments of the course end in a table of numbers: swing times of a long
//! pendulum, drop and rebound heights of balls, positions read off a video. This crate
//! turns such tables into the quantities the activities need, each with a standard error:
//!
//! - [`fit`]: least-squares fits of a line, a polynomial, a sinusoid and a damped
//!   sinusoid, with parameter standard errors from the covariance matrix
//!   s² (JᵀJ)⁻¹ and the residuals;
//! - [`measure`]: g ± σ from pendulum trials (per trial, with the amplitude correction,
//!   and from the T² against L regression), and e ± σ from drop tests;
//! - [`model_fit`]: an activity fitted to measured motion (g, L, c, k … with σ);
//! - [`table`]: CSV tables whose headers carry units (`L [ft]`, `T [s]`), read into SI;
//! - [`project`]: the video page's project files, read into such tables.
//!
//! ```
//! use dynlab_analysis::fit::{fit, Model};
//! let x = [0.0, 1.0, 2.0, 3.0];
//! let y = [1.0, 3.1, 4.9, 7.0];
//! let f = fit(Model::Line, &x, &y).unwrap();
//! assert!((f.value("b").unwrap() - 1.98).abs() < 1e-12);
//! ```

pub mod fit;
pub mod measure;
pub mod model_fit;
pub mod project;
pub mod table;

/// Why an analysis could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct AnalysisError {
    /// The column, parameter or option at fault.
    pub field: String,
    /// What is wrong, in words.
    pub message: String,
}

impl AnalysisError {
    /// An error about `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}
