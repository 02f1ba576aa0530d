//! The built-in activities as model files: each activity's equations typed in the model
//! format (`models/activities/<id>.toml`), embedded in the binary so that
//! `dynlab show ID --model > mine.toml` gives a student a file to edit and
//! `dynlab solve mine.toml` to run.
//!
//! Each file says in its header what the built-in activity does beyond it: impulsive
//! impacts (stacked-balls, ballistic-pendulum) are written as outputs of the parameters
//! and the ODE is the motion after them; slider-crank's steady-cycle results need a
//! quadrature the format lacks; pendulum-g's measured-period results need optional
//! parameters. `crates/model/tests/builtin.rs` runs every file against its activity.

/// Every built-in activity's model file: (activity id, file text), in the order of
/// [`dynlab_activities::all`].
pub const BUILTIN_MODELS: &[(&str, &str)] = &[
    (
        "elastic-pendulum",
        include_str!("../../../models/activities/elastic-pendulum.toml"),
    ),
    (
        "whirling-mass",
        include_str!("../../../models/activities/whirling-mass.toml"),
    ),
    (
        "spring-throw",
        include_str!("../../../models/activities/spring-throw.toml"),
    ),
    (
        "pendulum-g",
        include_str!("../../../models/activities/pendulum-g.toml"),
    ),
    (
        "stacked-balls",
        include_str!("../../../models/activities/stacked-balls.toml"),
    ),
    (
        "ballistic-pendulum",
        include_str!("../../../models/activities/ballistic-pendulum.toml"),
    ),
    (
        "slider-crank",
        include_str!("../../../models/activities/slider-crank.toml"),
    ),
];

/// The model file of built-in activity `id`, if it has one.
///
/// ```
/// let text = dynlab_model::builtin::builtin_model("elastic-pendulum").unwrap();
/// let model = dynlab_model::Model::parse(text).unwrap();
/// assert_eq!(model.id, "elastic-pendulum");
/// assert!(dynlab_model::builtin::builtin_model("no-such-activity").is_none());
/// ```
pub fn builtin_model(id: &str) -> Option<&'static str> {
    BUILTIN_MODELS
        .iter()
        .find(|(name, _)| *name == id)
        .map(|(_, text)| *text)
}

/// The ids of the activities that have a model file.
pub fn builtin_ids() -> impl Iterator<Item = &'static str> {
    BUILTIN_MODELS.iter().map(|(id, _)| *id)
}
