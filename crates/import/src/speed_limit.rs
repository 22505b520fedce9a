//! Default speed limits for lanes whose source gives none, per road type.
//!
//! | road type (CommonRoad `laneletType`, or the source's class) | default |
//! |---|---|
//! | `interstate`, `highway`, `freeway`, `access_ramp`, `exit_ramp` | 65 mph = 29.06 m/s |
//! | `country` | 55 mph = 24.59 m/s |
//! | `urban`, `intersection`, `driveWay`, `busLane`, `unknown` and anything else | 35 mph = 15.65 m/s |
//!
//! The US values match the recordings we ship (NGSIM US-101 is posted
//! 65 mph; Lankershim Blvd and Peachtree St 35 mph). Importers say in
//! `metadata.speed_limit_source` whether the file gave the limits or which
//! defaults were used.

/// 1 mph in m/s.
pub const MPH: f64 = 0.447_04;
/// Default limit on freeways and their ramps (m/s).
pub const FREEWAY: f64 = 65.0 * MPH;
/// Default limit on rural roads (m/s).
pub const COUNTRY: f64 = 55.0 * MPH;
/// Default limit on urban roads and anything unclassified (m/s).
pub const URBAN: f64 = 35.0 * MPH;

/// The default limit for a road type name.
pub fn default_for(road_type: &str) -> f64 {
    match road_type {
        "interstate" | "highway" | "freeway" | "access_ramp" | "exit_ramp" | "accessRamp"
        | "exitRamp" => FREEWAY,
        "country" => COUNTRY,
        _ => URBAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn freeway_default_is_65_mph() {
        assert!((default_for("interstate") - 29.0576).abs() < 1e-3);
        assert!((default_for("urban") - 15.6464).abs() < 1e-3);
        assert!(default_for("country") < default_for("highway"));
        assert_eq!(default_for("whatever"), URBAN);
    }
}
