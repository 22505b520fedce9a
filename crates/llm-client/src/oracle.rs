//! The `oracle` interpreter: the benchmark's labels compiled into schedules.
//!
//! An instruction's label is a list of primitive [`Intent`]s in execution order
//! (`data/point/README.md`) with its parameters. The one label rule that expands intents in a
//! road context into behaviours is [`point_schedule_dsl::label::expand`], re-exported here.
//!
//! The oracle returns the labelled behaviour sequence compiled into a schedule by the DSL
//! compiler ([`label_schedule`]): the upper bound of interpretation. The compiled default
//! schedule is then given the label's parameters: `stop` and `pull_over` end in a
//! decelerate-to-0 step (at the named point of interest when the context knows it), and a
//! labelled target speed sets the target of `accelerate`, `decelerate` and `keep_lane`
//! steps (capped at the speed limit).

use point_schedule_dsl::compiler::compile_intents;
use point_schedule_dsl::{Context, IntentSpec, Schedule};
use serde::{Deserialize, Serialize};

pub use point_schedule_dsl::Behaviour;

pub use point_schedule_dsl::intent::{Intent, Side};
pub use point_schedule_dsl::label::{LabelError, RoadContext, Role, expand, expand_intents};

/// An instruction's label: intents in execution order and their parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// The primitive intents, in execution order.
    pub intents: Vec<Intent>,
    /// The stated target speed (m/s), if any.
    #[serde(default)]
    pub target_speed_mps: Option<f64>,
    /// The named point of interest of a `pull_over` or `stop`, if any.
    #[serde(default)]
    pub poi: Option<String>,
}

impl Label {
    /// A label without parameters.
    pub fn new(intents: Vec<Intent>) -> Self {
        Self {
            intents,
            target_speed_mps: None,
            poi: None,
        }
    }
}

/// The label's behaviour sequence in `ctx` and its schedule, compiled from the label's
/// intents and parameters by [`point_schedule_dsl::compiler::compile_intents`].
pub fn label_schedule(
    label: &Label,
    ctx: &Context,
) -> Result<(Vec<Behaviour>, Schedule), LabelError> {
    let specs =
        IntentSpec::with_params(&label.intents, label.target_speed_mps, label.poi.as_deref());
    let schedule = compile_intents(&specs, ctx)?;
    Ok((schedule.behaviours.clone(), schedule))
}
