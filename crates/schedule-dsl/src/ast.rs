//! The typed AST of a schedule: one tree, two concrete forms (JSON via
//! serde, and the text syntax of [`crate::syntax`]).
//!
//! Field names here are the JSON keys, so a JSON pointer such as
//! `/steps/1/done/args/0/rhs/value` addresses the same node in both forms.
//! Optional fields deserialize from `null` or a missing key; they always
//! serialize (as `null` when absent), which is what the strict JSON Schema
//! of [`crate::schema`] demands.

pub use point_sim::behaviour::{Behaviour, PlannerStatus};
use point_sim::{LaneSlot, Side};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The schedule format version this build reads and writes.
pub const VERSION: u32 = 1;

/// Maximum nesting depth of a predicate: a bare atom has depth 1,
/// `all(any(not(atom)))` has depth 4.
pub const MAX_PREDICATE_DEPTH: usize = 4;

/// A schedule: the LLM's plan for one instruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Format version; must be 1.
    pub version: u32,
    /// The behaviour sequence c1..cm, planned before the steps. The steps
    /// reached from the first one by `next` must run these planners in this
    /// order.
    pub behaviours: Vec<Behaviour>,
    /// What the schedule understood the passenger to want: the intent
    /// sequence with its parameters (the side is the intent's; a named
    /// place; a target speed). Intent recognition is scored on it. Empty
    /// when the schedule does not say (hand-written schedules).
    #[serde(default)]
    pub intents: Vec<crate::intent::IntentSpec>,
    /// The steps; execution starts at the first.
    pub steps: Vec<Step>,
    /// Global guards, checked every tick while a step runs.
    #[serde(default)]
    pub guards: Vec<Guard>,
    /// A short rationale, kept for the trace.
    #[serde(default)]
    pub rationale: String,
}

/// One step: a planner call with its triggers.
///
/// Life of a step: it is *entered* (its timeout clock starts); if it has a
/// `start` condition, the `hold` planner runs until that condition holds;
/// then the step *starts*: vehicles are captured, `elapsed` and `traveled`
/// restart from zero and the step's own planner runs until `done` has held
/// for the `for` duration. The timeout counts from entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Identifier, unique among steps: `[A-Za-z_][A-Za-z0-9_]*`, not `end`.
    pub id: String,
    /// The planner this step runs.
    pub plan: PlannerCall,
    /// Vehicles captured when the step starts, referred to as
    /// `captured(name)` in `done`.
    #[serde(default)]
    pub capture: Vec<Capture>,
    /// An optional start condition, waited for while a holding planner runs.
    #[serde(default)]
    pub start: Option<StartCondition>,
    /// The completion predicate.
    pub done: Predicate,
    /// Debounce: `done` must hold continuously this long (s) to complete.
    #[serde(default, rename = "for")]
    pub debounce: Option<f64>,
    /// Optional bounded repetition of the whole step.
    #[serde(default)]
    pub repeat: Option<Repeat>,
    /// The mandatory timeout, counted from entry.
    pub timeout: Timeout,
    /// The step that follows completion; `null` ends the schedule.
    #[serde(default)]
    pub next: Option<String>,
}

/// A vehicle captured at step start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Capture {
    /// Name used in `captured(name)`.
    pub name: String,
    /// Which vehicle, relative to the ego at step start.
    pub vehicle: VehicleSlot,
}

/// A start condition: run `hold` until `when` holds, then start the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StartCondition {
    /// The condition to wait for.
    pub when: Predicate,
    /// The planner that holds meanwhile; must not change lanes.
    pub hold: PlannerCall,
}

/// A bounded loop: the step is run again after it completes, until `until`
/// holds (checked before every run, the first included) or it has run
/// `max_times` times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Repeat {
    /// Stop repeating once this holds.
    pub until: Predicate,
    /// The bound on runs (1..=10).
    pub max_times: u32,
}

/// The mandatory timeout of a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Timeout {
    /// Seconds from step entry.
    pub after: f64,
    /// What happens then.
    pub then: OnTimeout,
}

/// What a timeout does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum OnTimeout {
    /// End the schedule; the vehicle falls back to lane keeping.
    Abort,
    /// Go on with the step's `next`, as if it had completed.
    Skip,
    /// Go to another step.
    Goto {
        /// Its id.
        step: String,
    },
}

/// A global guard: interrupts whatever runs when its predicate holds.
/// Each guard fires at most once per run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Guard {
    /// Identifier, unique among guards.
    pub id: String,
    /// The interrupt condition. `elapsed` and `traveled` count from the
    /// start of the schedule.
    pub when: Predicate,
    /// Debounce (s): `when` must hold this long.
    #[serde(default, rename = "for")]
    pub debounce: Option<f64>,
    /// What the interrupt does.
    pub then: GuardAction,
}

/// What a guard does when it fires.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
pub enum GuardAction {
    /// End the schedule; the vehicle falls back to lane keeping.
    Abort,
    /// Switch to a step.
    Goto {
        /// Its id.
        step: String,
    },
    /// Switch to a behaviour: run this planner until it reports done, then
    /// end the schedule.
    Switch {
        /// The planner call.
        plan: PlannerCall,
    },
}

/// A planner call with typed parameters (SI units: m/s, m/s², s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "planner", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlannerCall {
    /// Keep lane.
    KeepLane {
        /// Target speed (m/s); the speed limit when null.
        target_speed: Option<f64>,
        /// Time headway to the leader (s); the planner's default when null.
        headway: Option<f64>,
    },
    /// Change one lane to the left.
    ChangeLeft {
        /// Target speed during and after the change (m/s).
        target_speed: Option<f64>,
    },
    /// Change one lane to the right.
    ChangeRight {
        /// Target speed during and after the change (m/s).
        target_speed: Option<f64>,
    },
    /// Accelerate in lane.
    Accelerate {
        /// Target speed (m/s).
        target_speed: f64,
        /// Acceleration limit (m/s², positive).
        accel: f64,
    },
    /// Decelerate in lane, optionally stopping at a point of interest.
    Decelerate {
        /// Target speed (m/s, 0 = stop).
        target_speed: f64,
        /// Deceleration limit (m/s², positive).
        decel: f64,
        /// Name of the point of interest to stop at.
        stop_at: Option<String>,
    },
}

impl PlannerCall {
    /// The behaviour this call realizes.
    pub fn behaviour(&self) -> Behaviour {
        match self {
            PlannerCall::KeepLane { .. } => Behaviour::KeepLane,
            PlannerCall::ChangeLeft { .. } => Behaviour::ChangeLeft,
            PlannerCall::ChangeRight { .. } => Behaviour::ChangeRight,
            PlannerCall::Accelerate { .. } => Behaviour::Accelerate,
            PlannerCall::Decelerate { .. } => Behaviour::Decelerate,
        }
    }

    /// The target speed, if the call sets one.
    pub fn target_speed(&self) -> Option<f64> {
        match self {
            PlannerCall::KeepLane { target_speed, .. }
            | PlannerCall::ChangeLeft { target_speed }
            | PlannerCall::ChangeRight { target_speed } => *target_speed,
            PlannerCall::Accelerate { target_speed, .. }
            | PlannerCall::Decelerate { target_speed, .. } => Some(*target_speed),
        }
    }

    /// Plain lane keeping at the speed limit.
    pub fn keep_lane() -> PlannerCall {
        PlannerCall::KeepLane {
            target_speed: None,
            headway: None,
        }
    }
}

/// A predicate over the scene graph, the step's clocks and the planner
/// status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Predicate {
    /// All hold.
    All {
        /// The operands (at least one).
        args: Vec<Predicate>,
    },
    /// At least one holds.
    Any {
        /// The operands (at least one).
        args: Vec<Predicate>,
    },
    /// Negation.
    Not {
        /// The operand.
        arg: Box<Predicate>,
    },
    /// A comparison of two like quantities. Undefined quantities (a vehicle
    /// that is not there, an unknown point of interest) make it false.
    Compare {
        /// The operator.
        cmp: CmpOp,
        /// Left-hand side.
        lhs: Quantity,
        /// Right-hand side.
        rhs: Quantity,
    },
    /// A lane exists on that side.
    LaneExists {
        /// Which side.
        side: Neighbour,
    },
    /// The ego is in the rightmost lane.
    IsRightmost,
    /// The ego is in the leftmost lane.
    IsLeftmost,
    /// The ego is in the given lane.
    InLane {
        /// Which lane.
        lane: LaneRef,
    },
    /// The running planner reported this status on the previous tick (never
    /// true on the tick a planner starts).
    PlannerIs {
        /// The status.
        status: PlannerStatus,
    },
}

impl Predicate {
    /// Nesting depth: 1 for an atom.
    pub fn depth(&self) -> usize {
        match self {
            Predicate::All { args } | Predicate::Any { args } => {
                1 + args.iter().map(Predicate::depth).max().unwrap_or(0)
            }
            Predicate::Not { arg } => 1 + arg.depth(),
            _ => 1,
        }
    }

    /// A comparison `lhs cmp rhs`.
    pub fn compare(lhs: Quantity, cmp: CmpOp, rhs: Quantity) -> Predicate {
        Predicate::Compare { cmp, lhs, rhs }
    }

    /// Conjunction.
    pub fn all(args: Vec<Predicate>) -> Predicate {
        Predicate::All { args }
    }

    /// Disjunction.
    pub fn any(args: Vec<Predicate>) -> Predicate {
        Predicate::Any { args }
    }
}

/// Comparison operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CmpOp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

impl CmpOp {
    /// Applies the operator.
    pub fn apply(self, a: f64, b: f64) -> bool {
        match self {
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
        }
    }

    /// The text-syntax symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Lt => "<",
            CmpOp::Le => "<=",
            CmpOp::Gt => ">",
            CmpOp::Ge => ">=",
        }
    }

    /// The operator with its operands swapped (`a < b` iff `b > a`).
    pub fn flipped(self) -> CmpOp {
        match self {
            CmpOp::Lt => CmpOp::Gt,
            CmpOp::Le => CmpOp::Ge,
            CmpOp::Gt => CmpOp::Lt,
            CmpOp::Ge => CmpOp::Le,
        }
    }
}

/// A left or right neighbour lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Neighbour {
    /// The left neighbour.
    Left,
    /// The right neighbour.
    Right,
}

/// A lane relative to the ego, for gaps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Lane {
    /// The ego's lane.
    Current,
    /// The left neighbour.
    Left,
    /// The right neighbour.
    Right,
}

impl Lane {
    /// The scene-graph slot.
    pub fn slot(self) -> LaneSlot {
        match self {
            Lane::Current => LaneSlot::Current,
            Lane::Left => LaneSlot::Left,
            Lane::Right => LaneSlot::Right,
        }
    }
}

/// Ahead of or behind the ego.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum GapSide {
    /// Ahead.
    Front,
    /// Behind.
    Rear,
}

impl GapSide {
    /// The scene-graph side.
    pub fn side(self) -> Side {
        match self {
            GapSide::Front => Side::Front,
            GapSide::Rear => Side::Rear,
        }
    }
}

/// A lane named in `in_lane`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LaneRef {
    /// The lane a lane-change step goes to (its start lane otherwise).
    Target,
    /// The lane the ego was in when the step started.
    Start,
    /// An absolute lane index, counted from the right (0 = rightmost).
    Index {
        /// The index.
        index: u32,
    },
}

/// A vehicle slot around the ego, resolved from the scene graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum VehicleSlot {
    /// Nearest vehicle ahead in the ego lane.
    Lead,
    /// Nearest vehicle behind in the ego lane.
    Rear,
    /// Nearest vehicle ahead in the left lane.
    LeftLead,
    /// Nearest vehicle behind in the left lane.
    LeftRear,
    /// Nearest vehicle ahead in the right lane.
    RightLead,
    /// Nearest vehicle behind in the right lane.
    RightRear,
}

impl VehicleSlot {
    /// All six slots.
    pub const ALL: [VehicleSlot; 6] = [
        VehicleSlot::Lead,
        VehicleSlot::Rear,
        VehicleSlot::LeftLead,
        VehicleSlot::LeftRear,
        VehicleSlot::RightLead,
        VehicleSlot::RightRear,
    ];

    /// The lane and side of the slot.
    pub fn place(self) -> (LaneSlot, Side) {
        match self {
            VehicleSlot::Lead => (LaneSlot::Current, Side::Front),
            VehicleSlot::Rear => (LaneSlot::Current, Side::Rear),
            VehicleSlot::LeftLead => (LaneSlot::Left, Side::Front),
            VehicleSlot::LeftRear => (LaneSlot::Left, Side::Rear),
            VehicleSlot::RightLead => (LaneSlot::Right, Side::Front),
            VehicleSlot::RightRear => (LaneSlot::Right, Side::Rear),
        }
    }

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            VehicleSlot::Lead => "lead",
            VehicleSlot::Rear => "rear",
            VehicleSlot::LeftLead => "left_lead",
            VehicleSlot::LeftRear => "left_rear",
            VehicleSlot::RightLead => "right_lead",
            VehicleSlot::RightRear => "right_rear",
        }
    }

    /// Parses a snake_case name.
    pub fn from_name(name: &str) -> Option<VehicleSlot> {
        VehicleSlot::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// A vehicle reference, resolved every tick.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "ref", rename_all = "snake_case", deny_unknown_fields)]
pub enum VehicleRef {
    /// Nearest vehicle ahead in the ego lane.
    Lead,
    /// Nearest vehicle behind in the ego lane.
    Rear,
    /// Nearest vehicle ahead in the left lane.
    LeftLead,
    /// Nearest vehicle behind in the left lane.
    LeftRear,
    /// Nearest vehicle ahead in the right lane.
    RightLead,
    /// Nearest vehicle behind in the right lane.
    RightRear,
    /// A vehicle captured when the step started, found again by track id
    /// in any of the six slots.
    Captured {
        /// The capture's name.
        name: String,
    },
}

impl VehicleRef {
    /// The slot, unless captured.
    pub fn slot(&self) -> Option<VehicleSlot> {
        Some(match self {
            VehicleRef::Lead => VehicleSlot::Lead,
            VehicleRef::Rear => VehicleSlot::Rear,
            VehicleRef::LeftLead => VehicleSlot::LeftLead,
            VehicleRef::LeftRear => VehicleSlot::LeftRear,
            VehicleRef::RightLead => VehicleSlot::RightLead,
            VehicleRef::RightRear => VehicleSlot::RightRear,
            VehicleRef::Captured { .. } => return None,
        })
    }

    /// The reference to a slot.
    pub fn of_slot(slot: VehicleSlot) -> VehicleRef {
        match slot {
            VehicleSlot::Lead => VehicleRef::Lead,
            VehicleSlot::Rear => VehicleRef::Rear,
            VehicleSlot::LeftLead => VehicleRef::LeftLead,
            VehicleSlot::LeftRear => VehicleRef::LeftRear,
            VehicleSlot::RightLead => VehicleRef::RightLead,
            VehicleSlot::RightRear => VehicleRef::RightRear,
        }
    }
}

/// Units of quantities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
pub enum Unit {
    /// Metres.
    #[serde(rename = "m")]
    M,
    /// Metres per second.
    #[serde(rename = "m/s")]
    MPerS,
    /// Metres per second squared.
    #[serde(rename = "m/s^2", alias = "m/s²", alias = "m/s2")]
    MPerS2,
    /// Seconds.
    #[serde(rename = "s")]
    S,
    /// A lane index or count (dimensionless; no unit in text).
    #[serde(rename = "lanes")]
    Lanes,
}

impl Unit {
    /// The unit as written (text and JSON); empty for lanes in text.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::M => "m",
            Unit::MPerS => "m/s",
            Unit::MPerS2 => "m/s^2",
            Unit::S => "s",
            Unit::Lanes => "lanes",
        }
    }

    /// What the unit measures, for messages.
    pub fn dimension(self) -> &'static str {
        match self {
            Unit::M => "a distance (m)",
            Unit::MPerS => "a speed (m/s)",
            Unit::MPerS2 => "an acceleration (m/s^2)",
            Unit::S => "a duration (s)",
            Unit::Lanes => "a lane count or index",
        }
    }
}

/// A quantity read from the scene, the step's clocks, or a constant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "q", rename_all = "snake_case", deny_unknown_fields)]
pub enum Quantity {
    /// Ego speed (m/s).
    Speed,
    /// Ego acceleration (m/s²).
    Accel,
    /// Speed limit at the ego (m/s).
    SpeedLimit,
    /// Bumper-to-bumper gap in a lane (m); +inf when no vehicle, undefined
    /// when the lane does not exist.
    Gap {
        /// Which lane.
        lane: Lane,
        /// Ahead or behind.
        side: GapSide,
    },
    /// A vehicle's speed minus the ego's (m/s).
    RelSpeed {
        /// The vehicle.
        vehicle: VehicleRef,
    },
    /// Time to collision with a vehicle (s); +inf when not closing.
    Ttc {
        /// The vehicle.
        vehicle: VehicleRef,
    },
    /// Time headway to a vehicle (s); +inf when the follower is stopped.
    Headway {
        /// The vehicle.
        vehicle: VehicleRef,
    },
    /// How far the ego is ahead of a vehicle, bumper to bumper (m):
    /// positive when the vehicle is behind, negative when ahead.
    AheadOf {
        /// The vehicle.
        vehicle: VehicleRef,
    },
    /// Index of the ego lane, from the right (0 = rightmost).
    LaneIndex,
    /// Number of lanes across the road.
    LaneCount,
    /// Distance along the route to a point of interest (m), negative once
    /// passed.
    DistTo {
        /// The point of interest.
        poi: String,
    },
    /// Time since the step (phase) started (s).
    Elapsed,
    /// Distance driven since the step (phase) started (m).
    Traveled,
    /// A constant with its unit.
    Const {
        /// The value.
        value: f64,
        /// Its unit.
        unit: Unit,
    },
}

impl Quantity {
    /// The quantity's unit.
    pub fn unit(&self) -> Unit {
        match self {
            Quantity::Speed | Quantity::SpeedLimit | Quantity::RelSpeed { .. } => Unit::MPerS,
            Quantity::Accel => Unit::MPerS2,
            Quantity::Gap { .. }
            | Quantity::AheadOf { .. }
            | Quantity::DistTo { .. }
            | Quantity::Traveled => Unit::M,
            Quantity::Ttc { .. } | Quantity::Headway { .. } | Quantity::Elapsed => Unit::S,
            Quantity::LaneIndex | Quantity::LaneCount => Unit::Lanes,
            Quantity::Const { unit, .. } => *unit,
        }
    }

    /// A constant.
    pub fn value(value: f64, unit: Unit) -> Quantity {
        Quantity::Const { value, unit }
    }

    /// The vehicle this quantity reads, if any.
    pub fn vehicle(&self) -> Option<&VehicleRef> {
        match self {
            Quantity::RelSpeed { vehicle }
            | Quantity::Ttc { vehicle }
            | Quantity::Headway { vehicle }
            | Quantity::AheadOf { vehicle } => Some(vehicle),
            _ => None,
        }
    }
}

/// Whether `id` is a valid identifier: `[A-Za-z_][A-Za-z0-9_]*`, at most 64
/// characters, and not the reserved word `end`.
pub fn is_identifier(id: &str) -> bool {
    let mut chars = id.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    (first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && id.len() <= 64
        && id != "end"
}
