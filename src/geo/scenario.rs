//! Scenarios given in WGS 84, made local.
//!
//! A scenario object may carry two keys besides the scenario's own:
//! - `coordinates`: `"local"` (default: x/y in the terrain's local frame,
//!   metres) or `"wgs84"`: `start` and `goal` are `[lon, lat, alt]`, an
//!   obstacle's `center` is `[lon, lat]` (cylinder) or `[lon, lat, alt]`
//!   (sphere), in degrees. Needs a geo-referenced terrain.
//! - `point_altitudes`: `"amsl"` (default: altitudes are heights above
//!   mean sea level, as the DEM's heights are) or `"agl"`: altitudes of
//!   `start`, `goal`, sphere centres and cylinder `top`s are heights above
//!   the ground under them (the DEM's bilinear height is added).
//!
//! Both keys are removed and the positions rewritten in local metres, so
//! the stored scenario is always local with absolute (AMSL) altitudes.

use serde_json::Value;

use crate::terrain::GeoFrame;
use crate::terrain::Terrain;

/// A problem with one field: (JSON pointer relative to the scenario, message).
pub type FieldError = (String, String);

/// True when the scenario object uses either key of the module doc.
pub fn wants_localizing(scenario: &Value) -> bool {
    scenario.get("coordinates").is_some() || scenario.get("point_altitudes").is_some()
}

fn choice<'a>(scenario: &'a Value, key: &str, allowed: &[&'a str]) -> Result<&'a str, FieldError> {
    match scenario.get(key) {
        None | Some(Value::Null) => Ok(allowed[0]),
        Some(Value::String(s)) if allowed.contains(&s.as_str()) => Ok(allowed
            .iter()
            .find(|a| **a == s)
            .copied()
            .unwrap_or(allowed[0])),
        Some(_) => Err((
            format!("/{key}"),
            format!("must be one of {}", allowed.join(", ")),
        )),
    }
}

/// Rewrites `scenario` (an object) by the module doc over `terrain`.
pub fn localize(
    scenario: &mut Value,
    terrain: &Terrain,
    frame: Option<&GeoFrame>,
) -> Result<(), Vec<FieldError>> {
    let wgs84 =
        choice(scenario, "coordinates", &["local", "wgs84"]).map_err(|e| vec![e])? == "wgs84";
    let agl = choice(scenario, "point_altitudes", &["amsl", "agl"]).map_err(|e| vec![e])? == "agl";
    if let Some(map) = scenario.as_object_mut() {
        map.remove("coordinates");
        map.remove("point_altitudes");
    }
    let projector = match (wgs84, frame) {
        (false, _) => None,
        (true, Some(f)) => Some(f.projector().map_err(|e| vec![("/coordinates".into(), e.to_string())])?),
        (true, None) => {
            return Err(vec![(
                "/coordinates".into(),
                format!(
                    "terrain {:?} has no coordinate reference system, so positions cannot be given in WGS 84; use local x/y",
                    terrain.name()
                ),
            )])
        }
    };
    let mut errors = Vec::new();
    // x/y of a [lon, lat, ...] or [x, y, ...] array, in local metres.
    let to_local = |arr: &mut Vec<Value>,
                    pointer: &str,
                    errors: &mut Vec<FieldError>|
     -> Option<(f64, f64)> {
        let (a, b) = (arr.first()?.as_f64()?, arr.get(1)?.as_f64()?);
        let Some(p) = &projector else {
            return Some((a, b));
        };
        match p.from_wgs84(a, b) {
            Ok((x, y)) => {
                let e = terrain.extent();
                if !e.contains(x, y) {
                    errors.push((
                        pointer.to_string(),
                        format!(
                            "longitude {a}, latitude {b} lies outside the terrain (local x {x:.1}, y {y:.1}; extent x {}..{}, y {}..{})",
                            e.x_min, e.x_max, e.y_min, e.y_max
                        ),
                    ));
                }
                arr[0] = Value::from(x);
                arr[1] = Value::from(y);
                Some((x, y))
            }
            Err(e) => {
                errors.push((pointer.to_string(), e.to_string()));
                None
            }
        }
    };
    let ground = |xy: Option<(f64, f64)>| xy.map(|(x, y)| terrain.height_at(x, y));
    let add_ground = |v: &mut Value, g: Option<f64>| {
        if let (true, Some(g), Some(h)) = (agl, g, v.as_f64()) {
            *v = Value::from(h + g);
        }
    };
    for key in ["start", "goal"] {
        if let Some(Value::Array(arr)) = scenario.get_mut(key) {
            let xy = to_local(arr, &format!("/{key}"), &mut errors);
            if let Some(z) = arr.get_mut(2) {
                add_ground(z, ground(xy));
            }
        }
    }
    if let Some(Value::Array(obstacles)) = scenario.get_mut("obstacles") {
        for (i, o) in obstacles.iter_mut().enumerate() {
            let pointer = format!("/obstacles/{i}/center");
            let mut xy = None;
            if let Some(Value::Array(c)) = o.get_mut("center") {
                xy = to_local(c, &pointer, &mut errors);
                if let Some(z) = c.get_mut(2) {
                    add_ground(z, ground(xy));
                }
            }
            if let Some(top) = o.get_mut("top") {
                add_ground(top, ground(xy));
            }
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::plane;
    use serde_json::json;

    #[test]
    fn local_agl_adds_the_ground() {
        let t = plane(101, 101, 10.0, (0.0, 0.0), 100.0, 0.1, 0.0).unwrap();
        let mut s = json!({"terrain": "t", "point_altitudes": "agl",
            "start": [100.0, 500.0, 50.0], "goal": [500.0, 100.0, 20.0],
            "obstacles": [{"type": "cylinder", "center": [300.0, 300.0], "radius": 5, "top": 10.0}]});
        localize(&mut s, &t, None).unwrap();
        assert!(s.get("point_altitudes").is_none());
        let z = |v: &Value| v.as_f64().unwrap();
        assert!((z(&s["start"][2]) - (50.0 + t.height_at(100.0, 500.0))).abs() < 1e-9);
        assert!((z(&s["goal"][2]) - (20.0 + t.height_at(500.0, 100.0))).abs() < 1e-9);
        assert!((z(&s["obstacles"][0]["top"]) - (10.0 + t.height_at(300.0, 300.0))).abs() < 1e-9);
    }

    #[test]
    fn wgs84_needs_a_frame_and_known_words() {
        let t = plane(101, 101, 10.0, (0.0, 0.0), 100.0, 0.0, 0.0).unwrap();
        let mut s = json!({"coordinates": "wgs84", "start": [1, 2, 3]});
        let e = localize(&mut s, &t, None).unwrap_err();
        assert_eq!(e[0].0, "/coordinates");
        let mut s = json!({"coordinates": "mercator"});
        assert_eq!(localize(&mut s, &t, None).unwrap_err()[0].0, "/coordinates");
        let mut s = json!({"point_altitudes": 3});
        assert_eq!(
            localize(&mut s, &t, None).unwrap_err()[0].0,
            "/point_altitudes"
        );
    }
}
