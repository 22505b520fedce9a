//! The CommonRoad XML document as the file states it: lanelets with their
//! bounds and links, obstacles with their states in the file's own time
//! steps, traffic lights, intersections and planning problems. Nothing is
//! resampled or converted here; `point-bench inspect --raw` prints this.
//!
//! Both formats are read:
//! - **2018b** keeps obstacles as `<obstacle>` with `<role>dynamic</role>`
//!   (or `static`) and speed limits as `<speedLimit>` in each lanelet;
//! - **2020a** has `<dynamicObstacle>` and `<staticObstacle>`, speed limits
//!   as traffic signs (`<trafficSignElement>` with an `additionalValue`,
//!   referenced by `<trafficSignRef>`), `<laneletType>`, traffic lights,
//!   stop lines and intersections.
//!
//! Positions given as a shape (a `<rectangle>` or `<circle>` with a
//! `<center>`, as the A9 file does) count as the shape's centre; intervals
//! (`<intervalStart>`/`<intervalEnd>`) count as their midpoint.

use crate::ImportError;
use roxmltree::{Document, Node};
use serde::Serialize;

/// A parsed CommonRoad file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawFile {
    /// `commonRoadVersion`: `2018b` or `2020a`.
    pub version: String,
    /// `benchmarkID`.
    pub benchmark_id: String,
    /// `timeStepSize` (s).
    pub dt: f64,
    /// `author`, `affiliation` and `source`, for attribution.
    pub attribution: String,
    /// The scenario tags (`highway`, `urban`, ...).
    pub tags: Vec<String>,
    /// Lanelets in file order.
    pub lanelets: Vec<RawLanelet>,
    /// Obstacles in file order, dynamic and static.
    pub obstacles: Vec<RawObstacle>,
    /// Speed-limit values of traffic signs by sign id (m/s).
    pub speed_signs: Vec<(u64, f64)>,
    /// Traffic lights.
    pub traffic_lights: Vec<RawTrafficLight>,
    /// Intersections: the lanelets inside each (the successors of its
    /// incomings).
    pub intersections: Vec<RawIntersection>,
    /// Planning problems.
    pub planning_problems: Vec<RawPlanningProblem>,
}

/// A lanelet as the file states it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawLanelet {
    /// `id`.
    pub id: u64,
    /// Left bound points.
    pub left: Vec<[f64; 2]>,
    /// Right bound points.
    pub right: Vec<[f64; 2]>,
    /// The centre points, `(left + right) / 2` point by point, as
    /// commonroad-io computes `center_vertices`.
    pub center: Vec<[f64; 2]>,
    /// Predecessor ids.
    pub predecessors: Vec<u64>,
    /// Successor ids.
    pub successors: Vec<u64>,
    /// `adjacentLeft`: the id and whether it runs the same way.
    pub adjacent_left: Option<(u64, bool)>,
    /// `adjacentRight`: the id and whether it runs the same way.
    pub adjacent_right: Option<(u64, bool)>,
    /// 2018b `<speedLimit>` (m/s).
    pub speed_limit: Option<f64>,
    /// 2020a `<laneletType>`s.
    pub types: Vec<String>,
    /// 2020a `<trafficSignRef>`s.
    pub traffic_signs: Vec<u64>,
    /// 2020a `<trafficLightRef>`s.
    pub traffic_lights: Vec<u64>,
    /// 2020a `<stopLine>`: its points, when it has them.
    pub stop_line: Option<Vec<[f64; 2]>>,
}

/// An obstacle as the file states it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawObstacle {
    /// `id`.
    pub id: u64,
    /// `dynamic` or `static`.
    pub role: String,
    /// `<type>` (`car`, `truck`, ...).
    pub kind: String,
    /// Box length (m): the rectangle's, a circle's diameter, a polygon's
    /// extent along x; `None` without a shape.
    pub length: Option<f64>,
    /// Box width (m), likewise.
    pub width: Option<f64>,
    /// The initial state, then the trajectory's states, in file order.
    pub states: Vec<RawState>,
}

/// One state of an obstacle or planning problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RawState {
    /// The time step (an index; time = step × `dt`).
    pub time_step: i64,
    /// Position (m).
    pub x: f64,
    /// Position (m).
    pub y: f64,
    /// Orientation (rad); `None` when the file gives none.
    pub orientation: Option<f64>,
    /// Velocity (m/s); `None` when the file gives none.
    pub velocity: Option<f64>,
}

/// A traffic light and its cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawTrafficLight {
    /// `id`.
    pub id: u64,
    /// `(colour, duration in time steps)` in cycle order.
    pub cycle: Vec<(String, u64)>,
    /// `timeOffset` (time steps).
    pub time_offset: i64,
    /// `active`.
    pub active: bool,
}

/// An intersection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawIntersection {
    /// `id`.
    pub id: u64,
    /// Incoming lanelets.
    pub incoming: Vec<u64>,
    /// Lanelets inside: the successors (right, straight, left) of the incomings.
    pub inside: Vec<u64>,
}

/// A planning problem.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawPlanningProblem {
    /// `id`.
    pub id: u64,
    /// The initial state.
    pub initial: RawState,
}

/// Parses the text of a CommonRoad file named `path` (for errors).
pub fn parse(text: &str, path: &str) -> Result<RawFile, ImportError> {
    let doc = Document::parse(text).map_err(|e| ImportError::Syntax {
        path: path.to_string(),
        at: format!("line {}, column {}", e.pos().row, e.pos().col),
        reason: e.to_string(),
    })?;
    let cx = Cx { doc: &doc, path };
    let root = doc.root_element();
    if !root.has_tag_name("commonRoad") {
        return Err(cx.bad(
            root,
            format!(
                "root element is <{}>, expected <commonRoad>",
                root.tag_name().name()
            ),
        ));
    }
    let version = root
        .attribute("commonRoadVersion")
        .unwrap_or("")
        .to_string();
    if !matches!(version.as_str(), "2018b" | "2020a") {
        return Err(cx.bad(
            root,
            format!("commonRoadVersion `{version}` is not supported (2018b or 2020a)"),
        ));
    }
    let dt = cx.attr_f64(root, "timeStepSize")?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(cx.bad(root, format!("timeStepSize must be positive, got {dt}")));
    }
    let attribution = ["author", "affiliation", "source"]
        .iter()
        .filter_map(|a| root.attribute(*a).map(|v| format!("{a}: {v}")))
        .collect::<Vec<_>>()
        .join("; ");
    let mut file = RawFile {
        version,
        benchmark_id: root.attribute("benchmarkID").unwrap_or("").to_string(),
        dt,
        attribution,
        tags: Vec::new(),
        lanelets: Vec::new(),
        obstacles: Vec::new(),
        speed_signs: Vec::new(),
        traffic_lights: Vec::new(),
        intersections: Vec::new(),
        planning_problems: Vec::new(),
    };
    for node in root.children().filter(Node::is_element) {
        match node.tag_name().name() {
            "scenarioTags" => {
                file.tags = elements(node)
                    .map(|t| t.tag_name().name().to_string())
                    .collect()
            }
            "lanelet" => file.lanelets.push(cx.lanelet(node)?),
            "obstacle" => file.obstacles.push(cx.obstacle(node, None)?),
            "dynamicObstacle" => file.obstacles.push(cx.obstacle(node, Some("dynamic"))?),
            "staticObstacle" => file.obstacles.push(cx.obstacle(node, Some("static"))?),
            "trafficSign" => {
                if let Some(v) = cx.speed_sign(node)? {
                    file.speed_signs.push((cx.id(node)?, v));
                }
            }
            "trafficLight" => file.traffic_lights.push(cx.traffic_light(node)?),
            "intersection" => file.intersections.push(cx.intersection(node)?),
            "planningProblem" => file.planning_problems.push(RawPlanningProblem {
                id: cx.id(node)?,
                initial: cx.state(cx.child(node, "initialState")?, "planning problem")?,
            }),
            _ => {}
        }
    }
    Ok(file)
}

fn elements<'a, 'i>(node: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children().filter(Node::is_element)
}

/// Traffic-sign ids that state a maximum speed: Germany's 274, the US
/// R2-1, and commonroad-io's `MAX_SPEED` name.
const SPEED_SIGNS: [&str; 4] = ["274", "R2-1", "MAX_SPEED", "2740"];

struct Cx<'a, 'i> {
    doc: &'a Document<'i>,
    path: &'a str,
}

impl<'a, 'i> Cx<'a, 'i> {
    fn bad(&self, node: Node, reason: impl Into<String>) -> ImportError {
        let pos = self.doc.text_pos_at(node.range().start);
        let what = match node.attribute("id") {
            Some(id) => format!("<{} id=\"{id}\">", node.tag_name().name()),
            None => format!("<{}>", node.tag_name().name()),
        };
        ImportError::invalid(self.path, format!("line {}: {what}", pos.row), reason)
    }

    fn child(&self, node: Node<'a, 'i>, name: &str) -> Result<Node<'a, 'i>, ImportError> {
        self.opt_child(node, name)
            .ok_or_else(|| self.bad(node, format!("missing <{name}>")))
    }

    fn opt_child(&self, node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
        node.children().find(|c| c.has_tag_name(name))
    }

    fn number(&self, node: Node) -> Result<f64, ImportError> {
        let t = node.text().unwrap_or("").trim();
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(node, format!("`{t}` is not a finite number")))
    }

    fn attr_f64(&self, node: Node, name: &str) -> Result<f64, ImportError> {
        let v = node
            .attribute(name)
            .ok_or_else(|| self.bad(node, format!("missing attribute {name}")))?;
        v.trim()
            .parse()
            .map_err(|_| self.bad(node, format!("attribute {name}=\"{v}\" is not a number")))
    }

    fn id(&self, node: Node) -> Result<u64, ImportError> {
        self.id_attr(node, "id")
    }

    fn id_attr(&self, node: Node, name: &str) -> Result<u64, ImportError> {
        let v = node
            .attribute(name)
            .ok_or_else(|| self.bad(node, format!("missing attribute {name}")))?;
        v.trim()
            .parse()
            .map_err(|_| self.bad(node, format!("attribute {name}=\"{v}\" is not an id")))
    }

    fn point(&self, node: Node<'a, 'i>) -> Result<[f64; 2], ImportError> {
        Ok([
            self.number(self.child(node, "x")?)?,
            self.number(self.child(node, "y")?)?,
        ])
    }

    fn points(&self, node: Node<'a, 'i>) -> Result<Vec<[f64; 2]>, ImportError> {
        elements(node)
            .filter(|c| c.has_tag_name("point"))
            .map(|p| self.point(p))
            .collect()
    }

    /// An `<exact>` value, or the midpoint of an interval.
    fn value(&self, node: Node<'a, 'i>) -> Result<f64, ImportError> {
        if let Some(e) = self.opt_child(node, "exact") {
            return self.number(e);
        }
        match (
            self.opt_child(node, "intervalStart"),
            self.opt_child(node, "intervalEnd"),
        ) {
            (Some(a), Some(b)) => Ok(0.5 * (self.number(a)? + self.number(b)?)),
            _ => Err(self.bad(node, "neither <exact> nor <intervalStart>/<intervalEnd>")),
        }
    }

    fn lanelet(&self, node: Node<'a, 'i>) -> Result<RawLanelet, ImportError> {
        let id = self.id(node)?;
        let left_node = self.child(node, "leftBound")?;
        let right_node = self.child(node, "rightBound")?;
        let left = self.points(left_node)?;
        let right = self.points(right_node)?;
        for (n, pts, name) in [
            (left_node, &left, "leftBound"),
            (right_node, &right, "rightBound"),
        ] {
            if pts.len() < 2 {
                return Err(self.bad(
                    n,
                    format!(
                        "lanelet {id}: {name} needs at least 2 points, got {}",
                        pts.len()
                    ),
                ));
            }
        }
        if left.len() != right.len() {
            return Err(self.bad(
                node,
                format!(
                    "lanelet {id}: leftBound has {} points and rightBound {}; CommonRoad pairs them point by point",
                    left.len(),
                    right.len()
                ),
            ));
        }
        let center = left
            .iter()
            .zip(&right)
            .map(|(l, r)| [0.5 * (l[0] + r[0]), 0.5 * (l[1] + r[1])])
            .collect();
        let refs = |name: &str| -> Result<Vec<u64>, ImportError> {
            elements(node)
                .filter(|c| c.has_tag_name(name))
                .map(|c| self.id_attr(c, "ref"))
                .collect()
        };
        let adjacent = |name: &str| -> Result<Option<(u64, bool)>, ImportError> {
            match self.opt_child(node, name) {
                None => Ok(None),
                Some(c) => {
                    let same = match c.attribute("drivingDir") {
                        Some("same") => true,
                        Some("opposite") => false,
                        other => {
                            return Err(self.bad(
                                c,
                                format!("drivingDir {other:?}, expected same or opposite"),
                            ));
                        }
                    };
                    Ok(Some((self.id_attr(c, "ref")?, same)))
                }
            }
        };
        let stop_line = match self.opt_child(node, "stopLine") {
            Some(s) => Some(self.points(s)?),
            None => None,
        };
        Ok(RawLanelet {
            id,
            left,
            right,
            center,
            predecessors: refs("predecessor")?,
            successors: refs("successor")?,
            adjacent_left: adjacent("adjacentLeft")?,
            adjacent_right: adjacent("adjacentRight")?,
            speed_limit: match self.opt_child(node, "speedLimit") {
                Some(s) => Some(self.number(s)?),
                None => None,
            },
            types: elements(node)
                .filter(|c| c.has_tag_name("laneletType"))
                .filter_map(|c| c.text().map(|t| t.trim().to_string()))
                .collect(),
            traffic_signs: refs("trafficSignRef")?,
            traffic_lights: refs("trafficLightRef")?,
            stop_line,
        })
    }

    fn position(&self, node: Node<'a, 'i>) -> Result<[f64; 2], ImportError> {
        if let Some(p) = self.opt_child(node, "point") {
            return self.point(p);
        }
        for shape in ["rectangle", "circle"] {
            if let Some(s) = self.opt_child(node, shape) {
                return self.point(self.child(s, "center")?);
            }
        }
        if let Some(poly) = self.opt_child(node, "polygon") {
            let pts = self.points(poly)?;
            if !pts.is_empty() {
                let n = pts.len() as f64;
                let (sx, sy) = pts
                    .iter()
                    .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
                return Ok([sx / n, sy / n]);
            }
        }
        Err(self.bad(
            node,
            "no <point>, <rectangle>, <circle> or <polygon> position",
        ))
    }

    fn state(&self, node: Node<'a, 'i>, whose: &str) -> Result<RawState, ImportError> {
        let time = self.child(node, "time")?;
        let t = self.value(time)?;
        if t.fract() != 0.0 || t.abs() > 1e9 {
            return Err(self.bad(
                time,
                format!("{whose}: time step {t} is not an integer index"),
            ));
        }
        let [x, y] = self.position(self.child(node, "position")?)?;
        let orientation = match self.opt_child(node, "orientation") {
            Some(o) => Some(self.value(o)?),
            None => None,
        };
        let velocity = match self.opt_child(node, "velocity") {
            Some(v) => Some(self.value(v)?),
            None => None,
        };
        Ok(RawState {
            time_step: t as i64,
            x,
            y,
            orientation,
            velocity,
        })
    }

    fn obstacle(&self, node: Node<'a, 'i>, role: Option<&str>) -> Result<RawObstacle, ImportError> {
        let id = self.id(node)?;
        let role = match role {
            Some(r) => r.to_string(),
            None => self
                .opt_child(node, "role")
                .and_then(|r| r.text())
                .map(|t| t.trim().to_string())
                .ok_or_else(|| self.bad(node, format!("obstacle {id}: missing <role>")))?,
        };
        let kind = self
            .opt_child(node, "type")
            .and_then(|t| t.text())
            .map(|t| t.trim().to_string())
            .ok_or_else(|| self.bad(node, format!("obstacle {id}: missing <type>")))?;
        let (length, width) = match self.opt_child(node, "shape") {
            None => (None, None),
            Some(s) => self.shape_box(s)?,
        };
        let whose = format!("obstacle {id}");
        let initial = self.opt_child(node, "initialState").ok_or_else(|| {
            self.bad(
                node,
                format!("obstacle {id}: no states (missing <initialState>)"),
            )
        })?;
        let mut states = vec![self.state(initial, &whose)?];
        if let Some(tr) = self.opt_child(node, "trajectory") {
            for s in elements(tr).filter(|c| c.has_tag_name("state")) {
                states.push(self.state(s, &whose)?);
            }
        }
        if let Some(w) = states.windows(2).find(|w| w[1].time_step <= w[0].time_step) {
            return Err(self.bad(
                node,
                format!(
                    "obstacle {id}: time step {} follows {}; steps must increase",
                    w[1].time_step, w[0].time_step
                ),
            ));
        }
        Ok(RawObstacle {
            id,
            role,
            kind,
            length,
            width,
            states,
        })
    }

    fn shape_box(&self, shape: Node<'a, 'i>) -> Result<(Option<f64>, Option<f64>), ImportError> {
        // A shape group: the first shape.
        let shape = self.opt_child(shape, "shapeGroup").unwrap_or(shape);
        if let Some(r) = self.opt_child(shape, "rectangle") {
            return Ok((
                Some(self.number(self.child(r, "length")?)?),
                Some(self.number(self.child(r, "width")?)?),
            ));
        }
        if let Some(c) = self.opt_child(shape, "circle") {
            let d = 2.0 * self.number(self.child(c, "radius")?)?;
            return Ok((Some(d), Some(d)));
        }
        if let Some(p) = self.opt_child(shape, "polygon") {
            let pts = self.points(p)?;
            let ext = |k: usize| {
                let lo = pts.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min);
                let hi = pts.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max);
                (hi - lo).is_finite().then_some(hi - lo)
            };
            return Ok((ext(0), ext(1)));
        }
        Ok((None, None))
    }

    fn speed_sign(&self, node: Node<'a, 'i>) -> Result<Option<f64>, ImportError> {
        for el in elements(node).filter(|c| c.has_tag_name("trafficSignElement")) {
            let sign = self
                .opt_child(el, "trafficSignID")
                .and_then(|s| s.text())
                .map(str::trim)
                .unwrap_or("");
            if SPEED_SIGNS.contains(&sign)
                && let Some(v) = self.opt_child(el, "additionalValue")
            {
                return Ok(Some(self.number(v)?));
            }
        }
        Ok(None)
    }

    fn traffic_light(&self, node: Node<'a, 'i>) -> Result<RawTrafficLight, ImportError> {
        let id = self.id(node)?;
        let mut cycle = Vec::new();
        let mut time_offset = 0;
        if let Some(c) = self.opt_child(node, "cycle") {
            for el in elements(c).filter(|e| e.has_tag_name("cycleElement")) {
                let d = self.number(self.child(el, "duration")?)?;
                if d < 0.0 || d.fract() != 0.0 {
                    return Err(
                        self.bad(el, format!("duration {d} is not a whole number of steps"))
                    );
                }
                let colour = self
                    .child(el, "color")?
                    .text()
                    .unwrap_or("")
                    .trim()
                    .to_string();
                cycle.push((colour, d as u64));
            }
            if let Some(o) = self.opt_child(c, "timeOffset") {
                time_offset = self.number(o)? as i64;
            }
        }
        let active = self
            .opt_child(node, "active")
            .and_then(|a| a.text())
            .is_none_or(|t| t.trim() != "false");
        Ok(RawTrafficLight {
            id,
            cycle,
            time_offset,
            active,
        })
    }

    fn intersection(&self, node: Node<'a, 'i>) -> Result<RawIntersection, ImportError> {
        let id = self.id(node)?;
        let mut incoming = Vec::new();
        let mut inside = Vec::new();
        for inc in elements(node).filter(|c| c.has_tag_name("incoming")) {
            for c in elements(inc) {
                match c.tag_name().name() {
                    "incomingLanelet" => incoming.push(self.id_attr(c, "ref")?),
                    "successorsRight" | "successorsStraight" | "successorsLeft" => {
                        inside.push(self.id_attr(c, "ref")?)
                    }
                    _ => {}
                }
            }
        }
        Ok(RawIntersection {
            id,
            incoming,
            inside,
        })
    }
}
