//! GeoPackage geometry blobs and the one projection nuPlan maps need.
//!
//! A GeoPackage geometry column holds `GeoPackageBinary`: the magic `GP`, a
//! version byte, a flags byte (bit 0 the byte order of the header, bits 1–3
//! the envelope kind, bit 4 "empty"), the `srs_id` (int32) and an optional
//! envelope of 0, 32, 48 or 64 bytes, followed by standard WKB. The header
//! is parsed here; the WKB by the `wkb` crate.
//!
//! nuPlan stores its map layers in WGS 84 longitude/latitude (`srs_id`
//! 4326) and the devkit reprojects them to the UTM zone named by the `meta`
//! table's `projectedCoordSystem` (`epsg:32611` …), the frame of the logs'
//! `ego_pose`. [`Utm`] does that forward projection (Krüger's series, well
//! below a millimetre inside a zone).

use geo_traits::{
    CoordTrait, GeometryTrait, GeometryType, LineStringTrait, MultiLineStringTrait,
    MultiPolygonTrait, PolygonTrait,
};
use point_sim::Vec2;

/// A decoded geometry: the parts this importer uses.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A line (a `LINESTRING`, or the parts of a `MULTILINESTRING` joined).
    Line(Vec<Vec2>),
    /// Polygon exterior rings, without the closing point (a `POLYGON` or
    /// each part of a `MULTIPOLYGON`).
    Polygons(Vec<Vec<Vec2>>),
}

/// A geometry blob split into its header's `srs_id` and decoded shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// The spatial reference system id of the header.
    pub srs_id: i32,
    /// The shape; `None` for an empty geometry.
    pub shape: Option<Shape>,
}

/// Decodes a GeoPackage geometry blob. The error says what is wrong.
pub fn decode(blob: &[u8]) -> Result<Geometry, String> {
    if blob.len() < 8 {
        return Err(format!(
            "geometry blob of {} bytes is shorter than the 8-byte GeoPackage header",
            blob.len()
        ));
    }
    if &blob[0..2] != b"GP" {
        return Err(format!(
            "geometry blob does not start with the GeoPackage magic \"GP\" (got {:02x} {:02x})",
            blob[0], blob[1]
        ));
    }
    if blob[2] != 0 {
        return Err(format!("unsupported GeoPackage binary version {}", blob[2]));
    }
    let flags = blob[3];
    let little = flags & 1 == 1;
    let envelope = match (flags >> 1) & 0b111 {
        0 => 0,
        1 => 32,
        2 | 3 => 48,
        4 => 64,
        k => {
            return Err(format!(
                "invalid envelope indicator {k} in the header flags"
            ));
        }
    };
    let empty = flags & 0b1_0000 != 0;
    let srs = [blob[4], blob[5], blob[6], blob[7]];
    let srs_id = if little {
        i32::from_le_bytes(srs)
    } else {
        i32::from_be_bytes(srs)
    };
    let start = 8 + envelope;
    if blob.len() < start {
        return Err(format!(
            "geometry blob of {} bytes ends inside its {envelope}-byte envelope",
            blob.len()
        ));
    }
    let wkb_bytes = &blob[start..];
    if empty && wkb_bytes.is_empty() {
        return Ok(Geometry {
            srs_id,
            shape: None,
        });
    }
    let geom = wkb::reader::read_wkb(wkb_bytes).map_err(|e| format!("bad WKB: {e}"))?;
    let shape = shape_of(&geom)?;
    Ok(Geometry { srs_id, shape })
}

fn line_of(line: &impl LineStringTrait<T = f64>) -> Vec<Vec2> {
    line.coords().map(|c| Vec2::new(c.x(), c.y())).collect()
}

fn ring_of(poly: &impl PolygonTrait<T = f64>) -> Option<Vec<Vec2>> {
    let mut ring = line_of(&poly.exterior()?);
    if ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    Some(ring)
}

fn shape_of(geom: &impl GeometryTrait<T = f64>) -> Result<Option<Shape>, String> {
    Ok(match geom.as_type() {
        GeometryType::LineString(l) => Some(Shape::Line(line_of(l))),
        GeometryType::MultiLineString(m) => {
            let mut points: Vec<Vec2> = Vec::new();
            for part in m.line_strings() {
                for p in line_of(&part) {
                    if points.last() != Some(&p) {
                        points.push(p);
                    }
                }
            }
            Some(Shape::Line(points))
        }
        GeometryType::Polygon(p) => Some(Shape::Polygons(ring_of(p).into_iter().collect())),
        GeometryType::MultiPolygon(m) => Some(Shape::Polygons(
            m.polygons().filter_map(|p| ring_of(&p)).collect(),
        )),
        GeometryType::Point(_) => return Err("a POINT where a line or polygon is expected".into()),
        GeometryType::MultiPoint(_) => {
            return Err("a MULTIPOINT where a line or polygon is expected".into());
        }
        GeometryType::GeometryCollection(_) => {
            return Err("a GEOMETRYCOLLECTION where a line or polygon is expected".into());
        }
        _ => return Err("an unsupported geometry type".into()),
    })
}

/// The forward projection from WGS 84 longitude/latitude (degrees) to one
/// UTM zone (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Utm {
    /// The zone, 1 to 60.
    pub zone: u32,
    /// Northern hemisphere (`326zz`) or southern (`327zz`).
    pub north: bool,
}

impl Utm {
    /// The zone of an EPSG code given as `epsg:32611`, `EPSG:32611` or
    /// `32611` (WGS 84 / UTM only). `None` for anything else.
    pub fn from_epsg(text: &str) -> Option<Utm> {
        let t = text.trim();
        let code = t
            .strip_prefix("epsg:")
            .or_else(|| t.strip_prefix("EPSG:"))
            .unwrap_or(t);
        let code: u32 = code.trim().parse().ok()?;
        let (north, zone) = match code {
            32601..=32660 => (true, code - 32600),
            32701..=32760 => (false, code - 32700),
            _ => return None,
        };
        Some(Utm { zone, north })
    }

    /// Easting and northing of longitude `lon` and latitude `lat` (degrees).
    pub fn project(&self, lon: f64, lat: f64) -> Vec2 {
        const A: f64 = 6_378_137.0;
        const F: f64 = 1.0 / 298.257_223_563;
        const K0: f64 = 0.9996;
        let n = F / (2.0 - F);
        let e = (F * (2.0 - F)).sqrt();
        let big_a = A / (1.0 + n) * (1.0 + n * n / 4.0 + n.powi(4) / 64.0);
        let alpha = [
            n / 2.0 - 2.0 * n * n / 3.0 + 5.0 * n.powi(3) / 16.0,
            13.0 * n * n / 48.0 - 3.0 * n.powi(3) / 5.0,
            61.0 * n.powi(3) / 240.0,
        ];
        let lon0 = f64::from(self.zone * 6) - 183.0;
        let phi = lat.to_radians();
        let dl = (lon - lon0).to_radians();
        let sin_phi = phi.sin();
        let t = (sin_phi.atanh() - e * (e * sin_phi).atanh()).sinh();
        let xi = t.atan2(dl.cos());
        let eta = (dl.sin() / (1.0 + t * t).sqrt()).atanh();
        let (mut x, mut y) = (eta, xi);
        for (j, a) in alpha.iter().enumerate() {
            let k = 2.0 * (j as f64 + 1.0);
            x += a * (k * xi).cos() * (k * eta).sinh();
            y += a * (k * xi).sin() * (k * eta).cosh();
        }
        let false_northing = if self.north { 0.0 } else { 10_000_000.0 };
        Vec2::new(500_000.0 + K0 * big_a * x, false_northing + K0 * big_a * y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_flags_and_envelope_are_honoured() {
        // POINT is refused; a little-endian LINESTRING with a 32-byte envelope decodes.
        let mut wkb = vec![1u8, 2, 0, 0, 0, 2, 0, 0, 0];
        for v in [1.0f64, 2.0, 3.0, 4.0] {
            wkb.extend(v.to_le_bytes());
        }
        let mut blob = b"GP\0\x03".to_vec();
        blob.extend(4326i32.to_le_bytes());
        blob.extend([0u8; 32]);
        blob.extend(&wkb);
        let g = decode(&blob).unwrap();
        assert_eq!(g.srs_id, 4326);
        assert_eq!(
            g.shape,
            Some(Shape::Line(vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)]))
        );
        assert!(decode(&blob[..20]).unwrap_err().contains("envelope"));
        assert!(decode(b"XX\0\x01\0\0\0\0").unwrap_err().contains("magic"));
        let truncated = &blob[..blob.len() - 4];
        assert!(decode(truncated).unwrap_err().contains("WKB"));
    }

    #[test]
    fn utm_central_meridian_and_zone_parsing() {
        let utm = Utm::from_epsg("epsg:32611").unwrap();
        assert_eq!(
            utm,
            Utm {
                zone: 11,
                north: true
            }
        );
        assert_eq!(Utm::from_epsg("EPSG:32748").map(|u| u.north), Some(false));
        assert!(Utm::from_epsg("epsg:4326").is_none());
        // On the central meridian at the equator: (500 000, 0).
        let p = utm.project(-117.0, 0.0);
        assert!((p.x - 500_000.0).abs() < 1e-6 && p.y.abs() < 1e-6, "{p:?}");
        // Las Vegas, against PROJ (EPSG:4326 -> EPSG:32611): within a millimetre.
        let p = utm.project(-115.17, 36.11);
        assert!((p.x - 664_712.824_115).abs() < 1e-3, "{p:?}");
        assert!((p.y - 3_997_699.687_481).abs() < 1e-3, "{p:?}");
    }
}
