//! Oriented-box collision queries, backed by parry2d (f64).
//!
//! parry2d uses glam types, so this module is the only place that converts
//! our [`OrientedBox`] into parry's `Pose` and `Cuboid`. It also gives
//! [`OrientedBox`] its collision methods, so that the geometry module needs
//! nothing from this one.

use crate::geometry::OrientedBox;
use parry2d_f64::math::{Pose as PPose, Vector as PVec};
use parry2d_f64::query;
use parry2d_f64::shape::Cuboid;

impl OrientedBox {
    /// Whether two boxes overlap (touching counts), by the separating-axis test
    /// in parry2d.
    pub fn intersects(&self, other: &OrientedBox) -> bool {
        boxes_intersect(self, other)
    }

    /// Euclidean distance between the two boxes (0 when they overlap).
    pub fn distance(&self, other: &OrientedBox) -> f64 {
        box_distance(self, other)
    }
}

fn to_parry(b: &OrientedBox) -> (PPose, Cuboid) {
    let pose = PPose::new(PVec::new(b.center.x, b.center.y), b.center.heading);
    let cuboid = Cuboid::new(PVec::new(b.length / 2.0, b.width / 2.0));
    (pose, cuboid)
}

/// Whether two oriented boxes overlap (touching counts).
pub fn boxes_intersect(a: &OrientedBox, b: &OrientedBox) -> bool {
    // Cheap bounding-circle rejection first, padded so rounding in the
    // radii can only let a pair through to the exact test, never reject it.
    let radius = |l: f64, w: f64| (l * l + w * w).sqrt();
    let r = 0.5 * (radius(a.length, a.width) + radius(b.length, b.width)) * (1.0 + 1e-9);
    if (a.center.position() - b.center.position()).norm_squared() > r * r {
        return false;
    }
    let (pa, ca) = to_parry(a);
    let (pb, cb) = to_parry(b);
    query::details::intersection_test_cuboid_cuboid(&pa.inv_mul(&pb), &ca, &cb)
}

/// Distance between two oriented boxes, 0 when they overlap.
pub fn box_distance(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let (pa, ca) = to_parry(a);
    let (pb, cb) = to_parry(b);
    query::details::distance_cuboid_cuboid(&pa.inv_mul(&pb), &ca, &cb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn axis_aligned_boxes() {
        let a = OrientedBox::new(Pose::new(0.0, 0.0, 0.0), 4.0, 2.0);
        let b = OrientedBox::new(Pose::new(4.5, 0.0, 0.0), 4.0, 2.0);
        assert!(!boxes_intersect(&a, &b));
        assert!((box_distance(&a, &b) - 0.5).abs() < 1e-9);
        let c = OrientedBox::new(Pose::new(3.9, 0.0, 0.0), 4.0, 2.0);
        assert!(boxes_intersect(&a, &c));
        assert_eq!(box_distance(&a, &c), 0.0);
    }

    #[test]
    fn rotated_box_reaches_further() {
        // A 4x2 box rotated 90° at x = 2.9 reaches down to x = 1.9 < 2: overlap.
        let a = OrientedBox::new(Pose::new(0.0, 0.0, 0.0), 4.0, 2.0);
        let b = OrientedBox::new(Pose::new(2.9, 0.0, std::f64::consts::FRAC_PI_2), 4.0, 2.0);
        assert!(boxes_intersect(&a, &b));
        let c = OrientedBox::new(Pose::new(3.1, 0.0, std::f64::consts::FRAC_PI_2), 4.0, 2.0);
        assert!(!boxes_intersect(&a, &c));
    }
}
