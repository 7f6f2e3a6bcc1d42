//! GeoJSON (RFC 7946): a FeatureCollection with the path as a LineString
//! of `[lon, lat, h]` and one Point per start, waypoint and goal.
//!
//! `h` is the absolute height the planner used: metres above mean sea
//! level as the DEM gives them. RFC 7946 §3.1.1 only says a third element
//! MAY be an altitude; the collection's `height_reference` property says
//! which (orthometric, not above the ellipsoid).

use serde_json::{json, Value};

use super::Mission;
use crate::terrain::HEIGHT_REFERENCE;

/// The FeatureCollection, or `None` without WGS 84 coordinates.
pub fn write(m: &Mission) -> Option<String> {
    let coords = m.wgs84()?;
    let line = json!({
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": {
            "job": m.job,
            "kind": "path",
            "algorithm": m.algorithm,
            "algorithm_spec": m.algorithm_spec,
            "seed": m.seed,
            "feasible": m.feasible,
            "cost": m.cost,
            "metrics": m.metrics,
            "crs": m.frame.as_ref().map(|f| json!({"epsg": f.epsg, "name": f.name, "proj": f.proj})),
            "height_reference": HEIGHT_REFERENCE,
        }
    });
    let mut features = vec![line];
    for (i, (p, c)) in m.points.iter().zip(&coords).enumerate() {
        features.push(json!({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": c},
            "properties": {
                "kind": p.role,
                "index": i,
                "local": p.local,
                "ground_m": p.ground,
                "agl_m": p.ground.map(|g| p.local[2] - g),
            }
        }));
    }
    let doc: Value = json!({"type": "FeatureCollection", "features": features});
    serde_json::to_string_pretty(&doc).ok()
}

#[cfg(test)]
mod tests {
    use super::super::test_support::mission;
    use super::*;

    #[test]
    fn collection_shape() {
        assert!(write(&mission(false)).is_none());
        let v: Value = serde_json::from_str(&write(&mission(true)).unwrap()).unwrap();
        assert_eq!(v["type"], "FeatureCollection");
        assert_eq!(v["features"].as_array().unwrap().len(), 4);
        assert_eq!(
            v["features"][0]["geometry"]["coordinates"][1],
            json!([105.61, -10.49, 150.5])
        );
        assert_eq!(v["features"][3]["properties"]["kind"], "goal");
        assert_eq!(v["features"][3]["properties"]["agl_m"], Value::Null);
    }
}
