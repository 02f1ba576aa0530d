//! # dynlab-activities: the activities of Interactive Dynamics
//!
//! The seven activities of Costanzo & Gray's *Collaborative Learning in Undergraduate
//! Dynamics Courses*, each in its own module that reads like its problem statement: a
//! header with the diagram, state and equations; the parameter table; the physics with the
//! paper's symbols; a results function with every result key of the course's contract.
//!
//! ```
//! use dynlab_activities::{find, Numerics};
//! let pendulum = find("elastic-pendulum").unwrap();
//! let mut params = pendulum.defaults();
//! params.set_text("k", "12 N/m").unwrap();
//! let outcome = pendulum.run(&params, &Numerics::default()).unwrap();
//! assert!(outcome.number("max_speed").unwrap() > 0.0);
//! ```

pub mod activity;
pub mod compare;
pub mod param;
pub mod report;
pub mod sweep;
pub mod units;
pub mod view;

pub mod ballistic_pendulum;
pub mod elastic_pendulum;
pub mod pendulum_g;
pub mod slider_crank;
pub mod spring_throw;
pub mod stacked_balls;
pub mod whirling_mass;

pub use activity::{
    Activity, ActivityError, Column, Numerics, Outcome, ResultSpec, ResultValue, Table,
};
pub use param::{ParamError, ParamSpec, Params};

/// Every activity, in the paper's order.
pub fn all() -> &'static [&'static dyn Activity] {
    &[
        &elastic_pendulum::ElasticPendulum,
        &whirling_mass::WhirlingMass,
        &spring_throw::SpringThrow,
        &pendulum_g::PendulumG,
        &stacked_balls::StackedBalls,
        &ballistic_pendulum::BallisticPendulum,
        &slider_crank::SliderCrank,
    ]
}

/// The activity with this id.
pub fn find(id: &str) -> Option<&'static dyn Activity> {
    all().iter().copied().find(|a| a.id() == id)
}

/// Parses `--set NAME=VALUE` assignments onto an activity's defaults and checks them.
pub fn params_from_text<'a>(
    activity: &dyn Activity,
    assignments: impl IntoIterator<Item = &'a str>,
) -> Result<Params<'_>, ParamError> {
    let mut p = activity.defaults();
    for a in assignments {
        let (name, value) = a.split_once('=').ok_or_else(|| {
            ParamError::new(a, "expected NAME=VALUE, e.g. m=0.25 or omega0=3000rpm")
        })?;
        p.set_text(name.trim(), value)?;
    }
    activity.check(&p)?;
    Ok(p)
}
