//! The map GeoPackage: lanes and connectors with their centerlines,
//! boundaries, neighbours and topology, the drivable areas and the
//! intersections.

use super::gpkg::{self, Shape, Utm};
use super::sql::{Cells, Db};
use crate::{ImportError, speed_limit};
use point_sim::lane_graph::{Boundaries, LaneKind};
use point_sim::polyline::Polyline;
use point_sim::{Lane, LaneId, MapSpec, Polygon, Vec2};
use std::collections::{BTreeMap, HashMap};

/// The layers a map must have.
pub(crate) const TABLES: [&str; 4] = [
    "lanes_polygons",
    "baseline_paths",
    "lane_connectors",
    "boundaries",
];

/// Width given to a connector whose neighbouring lanes give none (m).
const CONNECTOR_WIDTH: f64 = 3.5;

/// The imported map and what the metadata should say about it.
pub(crate) struct Map {
    /// The map.
    pub spec: MapSpec,
    /// Lanes and connectors that got the default speed limit.
    pub defaulted_limits: usize,
    /// Connector ids are `offset + lane_connectors.fid`.
    pub connector_offset: u32,
    /// The projection applied, if the layers were in longitude/latitude.
    pub projection: Option<String>,
}

/// Reads layers, decoding geometry in the right frame.
struct Reader<'a> {
    db: &'a Db,
    /// srs_id → whether it is geographic (WGS 84 lon/lat).
    geographic: HashMap<i32, bool>,
    utm: Option<Utm>,
    utm_name: Option<String>,
    projected: bool,
}

impl Reader<'_> {
    fn geometry_column(&self, table: &str) -> Result<String, ImportError> {
        if self.db.has_table("gpkg_geometry_columns")? {
            let cols = self.db.rows(
                "gpkg_geometry_columns",
                &format!(
                    "SELECT column_name FROM gpkg_geometry_columns WHERE table_name = '{table}'"
                ),
                |r| Ok(r.get::<_, String>(0).unwrap_or_default()),
            )?;
            if let Some(c) = cols.into_iter().next() {
                return Ok(c);
            }
        }
        let have = self.db.columns(table)?;
        ["geom", "geometry"]
            .into_iter()
            .find(|c| have.iter().any(|h| h == c))
            .map(str::to_string)
            .ok_or_else(|| {
                ImportError::invalid(
                    &self.db.path,
                    format!("table {table}"),
                    "has no geometry column",
                )
            })
    }

    /// Decodes a blob of `table` row `fid`, in the logs' frame.
    fn shape(&mut self, table: &str, fid: i64, blob: &[u8]) -> Result<Option<Shape>, ImportError> {
        let at = || format!("table {table} fid {fid}, geometry");
        let g = gpkg::decode(blob)
            .map_err(|reason| ImportError::invalid(&self.db.path, at(), reason))?;
        let Some(shape) = g.shape else {
            return Ok(None);
        };
        let geographic = self
            .geographic
            .get(&g.srs_id)
            .copied()
            .unwrap_or(g.srs_id == 4326);
        if !geographic {
            return Ok(Some(shape));
        }
        let Some(utm) = self.utm else {
            return Err(ImportError::invalid(
                &self.db.path,
                "table meta, key projectedCoordSystem",
                format!(
                    "{} is in longitude/latitude (srs_id {}) but the map names no WGS 84 / UTM \
                     projected system to put it in the logs' frame",
                    at(),
                    g.srs_id
                ),
            ));
        };
        self.projected = true;
        let p = |v: Vec<Vec2>| v.into_iter().map(|q| utm.project(q.x, q.y)).collect();
        Ok(Some(match shape {
            Shape::Line(l) => Shape::Line(p(l)),
            Shape::Polygons(ps) => Shape::Polygons(ps.into_iter().map(p).collect()),
        }))
    }

    fn line(&mut self, table: &str, fid: i64, blob: &[u8]) -> Result<Polyline, ImportError> {
        let bad = |reason: String| {
            ImportError::invalid(
                &self.db.path,
                format!("table {table} fid {fid}, geometry"),
                reason,
            )
        };
        match self.shape(table, fid, blob)? {
            Some(Shape::Line(points)) => {
                let mut pts: Vec<Vec2> = Vec::with_capacity(points.len());
                for q in points {
                    if pts.last().is_none_or(|l| (q - l).norm() > 1e-6) {
                        pts.push(q);
                    }
                }
                Polyline::new(pts).map_err(|e| bad(format!("not a usable line: {e}")))
            }
            Some(Shape::Polygons(_)) => Err(bad("a polygon where a line is expected".into())),
            None => Err(bad("empty".into())),
        }
    }

    fn polygons(&mut self, table: &str) -> Result<Vec<Polygon>, ImportError> {
        if !self.db.has_table(table)? {
            return Ok(Vec::new());
        }
        let geom = self.geometry_column(table)?;
        let path = self.db.path.clone();
        let rows = self.db.rows(
            table,
            &format!("SELECT fid, \"{geom}\" FROM \"{table}\" ORDER BY fid"),
            |row| {
                let c = Cells {
                    row,
                    path: &path,
                    at: format!("table {table}"),
                };
                let fid = c.i64(0, "fid")?;
                let c = Cells {
                    row,
                    path: &path,
                    at: format!("table {table} fid {fid}"),
                };
                Ok((fid, c.blob(1, &geom)?))
            },
        )?;
        let mut out = Vec::new();
        for (fid, blob) in rows {
            match self.shape(table, fid, &blob)? {
                Some(Shape::Polygons(ps)) => out.extend(
                    ps.into_iter()
                        .filter(|p| p.len() >= 3)
                        .map(|points| Polygon { points }),
                ),
                Some(Shape::Line(_)) => {
                    return Err(ImportError::invalid(
                        &path,
                        format!("table {table} fid {fid}, geometry"),
                        "a line where a polygon is expected",
                    ));
                }
                None => {}
            }
        }
        Ok(out)
    }
}

/// A lane row of `lanes_polygons`.
struct LaneRow {
    fid: i64,
    index: i64,
    group: i64,
    limit: Option<f64>,
    left: Option<i64>,
    right: Option<i64>,
    area: f64,
}

/// Mean distance between two boundaries, measured from the centerline's
/// vertices.
fn width_between(center: &Polyline, left: &Polyline, right: &Polyline) -> Option<f64> {
    let mut sum = 0.0;
    let pts = center.points();
    for p in pts {
        let dl = left.project(*p).d.abs();
        let dr = right.project(*p).d.abs();
        sum += dl + dr;
    }
    let w = sum / pts.len() as f64;
    (w.is_finite() && w > 0.1).then_some(w)
}

/// `line` in the travel direction of `center`: reversed when its start is
/// nearer the centerline's end.
fn along(line: Polyline, center: &Polyline) -> Polyline {
    let pts = line.points();
    let (a, b) = (
        center.points()[0],
        *center.points().last().unwrap_or(&center.points()[0]),
    );
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if (first - a).norm() + (last - b).norm() > (first - b).norm() + (last - a).norm() {
        Polyline::new(pts.iter().rev().copied().collect()).unwrap_or(line)
    } else {
        line
    }
}

fn polygon_area(points: &[Vec2]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (p, q) = (points[i], points[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// Reads the map.
pub(crate) fn read(db: &Db) -> Result<Map, ImportError> {
    db.require(&TABLES, "a nuPlan map GeoPackage")?;
    db.require_columns(
        "lanes_polygons",
        &[
            "fid",
            "lane_index",
            "lane_group_fid",
            "speed_limit_mps",
            "left_boundary_fid",
            "right_boundary_fid",
        ],
    )?;
    db.require_columns("baseline_paths", &["fid", "lane_fid", "lane_connector_fid"])?;
    db.require_columns(
        "lane_connectors",
        &["fid", "exit_lane_fid", "entry_lane_fid", "speed_limit_mps"],
    )?;
    db.require_columns("boundaries", &["fid"])?;
    let path = db.path.clone();

    // The frame: WGS 84 layers are projected to meta.projectedCoordSystem.
    let mut geographic = HashMap::new();
    if db.has_table("gpkg_spatial_ref_sys")? {
        for (id, org, code) in db.rows(
            "gpkg_spatial_ref_sys",
            "SELECT srs_id, organization, organization_coordsys_id FROM gpkg_spatial_ref_sys",
            |r| {
                Ok((
                    r.get::<_, i64>(0).unwrap_or(-1),
                    r.get::<_, Option<String>>(1)
                        .ok()
                        .flatten()
                        .unwrap_or_default(),
                    r.get::<_, Option<i64>>(2).ok().flatten().unwrap_or(-1),
                ))
            },
        )? {
            let geo = org.eq_ignore_ascii_case("epsg") && code == 4326;
            geographic.insert(id as i32, geo);
        }
    }
    let mut utm_name = None;
    if db.has_table("meta")? {
        let v = db.rows(
            "meta",
            "SELECT value FROM meta WHERE key = 'projectedCoordSystem'",
            |r| {
                Ok(r.get::<_, Option<String>>(0)
                    .ok()
                    .flatten()
                    .unwrap_or_default())
            },
        )?;
        utm_name = v.into_iter().next();
    }
    let utm = utm_name.as_deref().and_then(Utm::from_epsg);
    let mut rd = Reader {
        db,
        geographic,
        utm,
        utm_name,
        projected: false,
    };

    // Boundaries by fid.
    let geom = rd.geometry_column("boundaries")?;
    let rows = db.rows(
        "boundaries",
        &format!("SELECT fid, \"{geom}\" FROM boundaries ORDER BY fid"),
        |row| {
            let c = Cells {
                row,
                path: &path,
                at: "table boundaries".into(),
            };
            let fid = c.i64(0, "fid")?;
            let c = Cells {
                row,
                path: &path,
                at: format!("table boundaries fid {fid}"),
            };
            Ok((fid, c.blob(1, &geom)?))
        },
    )?;
    let mut boundaries: HashMap<i64, Polyline> = HashMap::new();
    for (fid, blob) in rows {
        boundaries.insert(fid, rd.line("boundaries", fid, &blob)?);
    }

    // Centerlines by lane / connector fid.
    let geom = rd.geometry_column("baseline_paths")?;
    let rows = db.rows(
        "baseline_paths",
        &format!(
            "SELECT fid, lane_fid, lane_connector_fid, \"{geom}\" FROM baseline_paths ORDER BY fid"
        ),
        |row| {
            let c = Cells {
                row,
                path: &path,
                at: "table baseline_paths".into(),
            };
            let fid = c.i64(0, "fid")?;
            let c = Cells {
                row,
                path: &path,
                at: format!("table baseline_paths fid {fid}"),
            };
            Ok((
                fid,
                c.opt_i64(1, "lane_fid")?,
                c.opt_i64(2, "lane_connector_fid")?,
                c.blob(3, &geom)?,
            ))
        },
    )?;
    let mut lane_lines: HashMap<i64, Polyline> = HashMap::new();
    let mut conn_lines: HashMap<i64, Polyline> = HashMap::new();
    for (fid, lane, conn, blob) in rows {
        let line = rd.line("baseline_paths", fid, &blob)?;
        match (lane, conn) {
            (Some(l), _) => {
                lane_lines.insert(l, line);
            }
            (None, Some(c)) => {
                conn_lines.insert(c, line);
            }
            (None, None) => {
                return Err(ImportError::invalid(
                    &path,
                    format!("table baseline_paths fid {fid}"),
                    "names neither a lane_fid nor a lane_connector_fid",
                ));
            }
        }
    }

    // Lanes.
    let geom = rd.geometry_column("lanes_polygons")?;
    let rows = db.rows(
        "lanes_polygons",
        &format!(
            "SELECT fid, lane_index, lane_group_fid, speed_limit_mps, left_boundary_fid, \
             right_boundary_fid, \"{geom}\" FROM lanes_polygons ORDER BY fid"
        ),
        |row| {
            let c = Cells {
                row,
                path: &path,
                at: "table lanes_polygons".into(),
            };
            let fid = c.i64(0, "fid")?;
            let c = Cells {
                row,
                path: &path,
                at: format!("table lanes_polygons fid {fid}"),
            };
            Ok((
                fid,
                c.i64(1, "lane_index")?,
                c.i64(2, "lane_group_fid")?,
                c.opt_f64(3, "speed_limit_mps")?,
                c.opt_i64(4, "left_boundary_fid")?,
                c.opt_i64(5, "right_boundary_fid")?,
                c.blob(6, &geom)?,
            ))
        },
    )?;
    let mut lanes_rows = Vec::new();
    for (fid, index, group, limit, left, right, blob) in rows {
        let area = match rd.shape("lanes_polygons", fid, &blob)? {
            Some(Shape::Polygons(ps)) => ps.iter().map(|p| polygon_area(p)).sum(),
            _ => 0.0,
        };
        lanes_rows.push(LaneRow {
            fid,
            index,
            group,
            limit,
            left,
            right,
            area,
        });
    }
    let groups: Option<std::collections::HashSet<i64>> = if db.has_table("lane_groups_polygons")? {
        Some(
            db.rows(
                "lane_groups_polygons",
                "SELECT fid FROM lane_groups_polygons",
                |r| Ok(r.get::<_, i64>(0).unwrap_or(-1)),
            )?
            .into_iter()
            .collect(),
        )
    } else {
        None
    };

    let id_of = |fid: i64, table: &str| -> Result<u32, ImportError> {
        u32::try_from(fid).map_err(|_| {
            ImportError::invalid(
                &path,
                format!("table {table} fid {fid}"),
                "fid does not fit a lane id (0 to 2^32-1)",
            )
        })
    };
    let max_lane = lanes_rows.iter().map(|l| l.fid).max().unwrap_or(-1);
    let connector_offset = id_of(max_lane + 1, "lanes_polygons")?;
    let urban = speed_limit::default_for("urban");
    let mut defaulted = 0usize;
    let mut lanes: Vec<Lane> = Vec::new();
    let mut by_fid: HashMap<i64, usize> = HashMap::new();
    let mut by_group: BTreeMap<i64, BTreeMap<i64, i64>> = BTreeMap::new();
    for l in &lanes_rows {
        let at = format!("table lanes_polygons fid {}", l.fid);
        if let Some(g) = &groups
            && !g.contains(&l.group)
        {
            return Err(ImportError::invalid(
                &path,
                format!("{at}, column lane_group_fid"),
                format!("names no row of table lane_groups_polygons ({})", l.group),
            ));
        }
        if let Some(other) = by_group.entry(l.group).or_default().insert(l.index, l.fid) {
            return Err(ImportError::invalid(
                &path,
                format!("{at}, column lane_index"),
                format!(
                    "lane_index {} repeats that of fid {other} in lane group {}",
                    l.index, l.group
                ),
            ));
        }
        let Some(center) = lane_lines.get(&l.fid).cloned() else {
            return Err(ImportError::invalid(
                &path,
                at,
                "has no centerline in table baseline_paths (lane_fid)",
            ));
        };
        let bound = |fid: Option<i64>, col: &str| -> Result<Option<Polyline>, ImportError> {
            match fid {
                None => Ok(None),
                Some(b) => boundaries
                    .get(&b)
                    .cloned()
                    .map(|p| Some(along(p, &center)))
                    .ok_or_else(|| {
                        ImportError::invalid(
                            &path,
                            format!("{at}, column {col}"),
                            format!("names no row of table boundaries ({b})"),
                        )
                    }),
            }
        };
        let left = bound(l.left, "left_boundary_fid")?;
        let right = bound(l.right, "right_boundary_fid")?;
        let width = match (&left, &right) {
            (Some(a), Some(b)) => width_between(&center, a, b),
            _ => None,
        }
        .or_else(|| {
            let w = l.area / center.length();
            (w.is_finite() && w > 0.1).then_some(w)
        })
        .unwrap_or(CONNECTOR_WIDTH);
        let speed = match l.limit {
            Some(v) if v.is_finite() && v > 0.0 => v,
            _ => {
                defaulted += 1;
                urban
            }
        };
        by_fid.insert(l.fid, lanes.len());
        lanes.push(Lane {
            id: LaneId(id_of(l.fid, "lanes_polygons")?),
            kind: LaneKind::Lane,
            centerline: center,
            width,
            boundaries: left
                .zip(right)
                .map(|(left, right)| Boundaries { left, right }),
            speed_limit: speed,
            left: None,
            right: None,
            successors: Vec::new(),
            predecessors: Vec::new(),
            left_opposite: None,
            merges_into: None,
        });
    }
    // Neighbours: nuPlan counts lane_index from the left (0 leftmost);
    // index i's left neighbour is i - 1 and its right neighbour i + 1.
    for members in by_group.values() {
        for (&index, &fid) in members {
            let i = by_fid[&fid];
            lanes[i].left = members.get(&(index - 1)).map(|f| lanes[by_fid[f]].id);
            lanes[i].right = members.get(&(index + 1)).map(|f| lanes[by_fid[f]].id);
        }
    }

    // Connectors: exit_lane_fid is the lane traffic comes FROM (the lane
    // it exits), entry_lane_fid the lane it goes TO (the lane it enters).
    let rows = db.rows(
        "lane_connectors",
        "SELECT fid, exit_lane_fid, entry_lane_fid, speed_limit_mps FROM lane_connectors ORDER BY fid",
        |row| {
            let c = Cells { row, path: &path, at: "table lane_connectors".into() };
            let fid = c.i64(0, "fid")?;
            let c = Cells { row, path: &path, at: format!("table lane_connectors fid {fid}") };
            Ok((fid, c.i64(1, "exit_lane_fid")?, c.i64(2, "entry_lane_fid")?, c.opt_f64(3, "speed_limit_mps")?))
        },
    )?;
    for (fid, from, to, limit) in rows {
        let at = format!("table lane_connectors fid {fid}");
        let lane_at = |lane: i64, col: &str| {
            by_fid.get(&lane).copied().ok_or_else(|| {
                ImportError::invalid(
                    &path,
                    format!("{at}, column {col}"),
                    format!("names no row of table lanes_polygons ({lane})"),
                )
            })
        };
        let (pi, si) = (
            lane_at(from, "exit_lane_fid")?,
            lane_at(to, "entry_lane_fid")?,
        );
        let Some(center) = conn_lines.get(&fid).cloned() else {
            return Err(ImportError::invalid(
                &path,
                at,
                "has no centerline in table baseline_paths (lane_connector_fid)",
            ));
        };
        let id = LaneId(
            connector_offset
                .checked_add(id_of(fid, "lane_connectors")?)
                .ok_or_else(|| ImportError::invalid(&path, &at, "fid does not fit a lane id"))?,
        );
        let speed = match limit {
            Some(v) if v.is_finite() && v > 0.0 => v,
            _ => {
                defaulted += 1;
                urban
            }
        };
        let width = (lanes[pi].width + lanes[si].width) / 2.0;
        let (pid, sid) = (lanes[pi].id, lanes[si].id);
        lanes[pi].successors.push(id);
        lanes[si].predecessors.push(id);
        lanes.push(Lane {
            id,
            kind: LaneKind::Connector,
            centerline: center,
            width,
            boundaries: None,
            speed_limit: speed,
            left: None,
            right: None,
            successors: vec![sid],
            predecessors: vec![pid],
            left_opposite: None,
            merges_into: None,
        });
    }

    let mut drivable_areas = rd.polygons("drivable_area")?;
    drivable_areas.extend(rd.polygons("generic_drivable_areas")?);
    let intersections = rd.polygons("intersections")?;
    let projection = rd
        .projected
        .then(|| rd.utm_name.clone().unwrap_or_default());
    Ok(Map {
        spec: MapSpec {
            lanes,
            drivable_areas,
            intersections,
        },
        defaulted_limits: defaulted,
        connector_offset,
        projection,
    })
}
