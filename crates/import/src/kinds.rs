//! Agent kinds of the source formats mapped onto [`AgentKind`], and the
//! nominal box of each kind for sources that record no shape.
//!
//! | source type | kind |
//! |---|---|
//! | CommonRoad `car`, `taxi`, `priorityVehicle`, `parkedVehicle`, `unknown`; nuPlan `vehicle`; AV2 `vehicle`, `unknown` | `vehicle` |
//! | CommonRoad `truck`, `train` (nearest box: a long vehicle) | `truck` |
//! | CommonRoad `bus`; AV2 `bus` | `bus` |
//! | CommonRoad `motorcycle`; AV2 `motorcyclist` | `motorcycle` |
//! | CommonRoad `bicycle`; nuPlan `bicycle`; AV2 `cyclist`, `riderless_bicycle` | `cyclist` |
//! | CommonRoad `pedestrian`; nuPlan `pedestrian`; AV2 `pedestrian` | `pedestrian` |
//! | CommonRoad `constructionZone`, `roadBoundary`, `building`, `pillar`, `median_strip`; nuPlan `traffic_cone`, `barrier`, `czone_sign`, `generic_object`; AV2 `static`, `construction`, `background` | `static_object` |
//!
//! A type none of the formats defines is an error naming it, not a guess.

use point_sim::AgentKind;

/// The kind of a CommonRoad obstacle type (`car`, `truck`, ...).
pub fn commonroad_kind(name: &str) -> Option<AgentKind> {
    Some(match name {
        "car" | "taxi" | "priorityVehicle" | "parkedVehicle" | "unknown" => AgentKind::Vehicle,
        "truck" | "train" => AgentKind::Truck,
        "bus" => AgentKind::Bus,
        "motorcycle" => AgentKind::Motorcycle,
        "bicycle" => AgentKind::Cyclist,
        "pedestrian" => AgentKind::Pedestrian,
        "constructionZone" | "roadBoundary" | "building" | "pillar" | "median_strip" => {
            AgentKind::StaticObject
        }
        _ => return None,
    })
}

/// The kind of a nuPlan `category.name`.
pub fn nuplan_kind(name: &str) -> Option<AgentKind> {
    Some(match name {
        "vehicle" => AgentKind::Vehicle,
        "bicycle" => AgentKind::Cyclist,
        "pedestrian" => AgentKind::Pedestrian,
        "traffic_cone" | "barrier" | "czone_sign" | "generic_object" => AgentKind::StaticObject,
        _ => return None,
    })
}

/// The kind of an Argoverse 2 `object_type`.
pub fn av2_kind(name: &str) -> Option<AgentKind> {
    Some(match name {
        "vehicle" | "unknown" => AgentKind::Vehicle,
        "bus" => AgentKind::Bus,
        "motorcyclist" => AgentKind::Motorcycle,
        "cyclist" | "riderless_bicycle" => AgentKind::Cyclist,
        "pedestrian" => AgentKind::Pedestrian,
        "static" | "construction" | "background" => AgentKind::StaticObject,
        _ => return None,
    })
}

/// The nominal box (length, width) in m of a kind, for sources without
/// shapes (Argoverse 2): a mid-size car, a rigid truck, a city bus, a
/// motorcycle, a bicycle, a pedestrian and a 1 m object.
pub fn nominal_box(kind: AgentKind) -> (f64, f64) {
    match kind {
        AgentKind::Vehicle => (4.5, 1.8),
        AgentKind::Truck => (10.0, 2.5),
        AgentKind::Bus => (12.0, 2.55),
        AgentKind::Motorcycle => (2.2, 0.8),
        AgentKind::Cyclist => (1.8, 0.6),
        AgentKind::Pedestrian => (0.6, 0.6),
        AgentKind::StaticObject => (1.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_maps_its_vehicle_types_to_vehicles() {
        assert_eq!(commonroad_kind("car"), Some(AgentKind::Vehicle));
        assert_eq!(commonroad_kind("truck"), Some(AgentKind::Truck));
        assert_eq!(commonroad_kind("bicycle"), Some(AgentKind::Cyclist));
        assert_eq!(nuplan_kind("vehicle"), Some(AgentKind::Vehicle));
        assert_eq!(av2_kind("motorcyclist"), Some(AgentKind::Motorcycle));
        assert_eq!(commonroad_kind("spaceship"), None);
        assert_eq!(nuplan_kind("car"), None);
    }

    #[test]
    fn nominal_boxes_grow_from_pedestrian_to_bus() {
        let area = |k| {
            let (l, w) = nominal_box(k);
            l * w
        };
        assert!(area(AgentKind::Pedestrian) < area(AgentKind::Cyclist));
        assert!(area(AgentKind::Cyclist) < area(AgentKind::Vehicle));
        assert!(area(AgentKind::Vehicle) < area(AgentKind::Truck));
        assert!(area(AgentKind::Truck) < area(AgentKind::Bus));
    }
}
