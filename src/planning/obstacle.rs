//! Obstacles: vertical cylinders (optionally with a flat top) and spheres.

use super::bounds::{MAX_ALTITUDE, MAX_COORDINATE, MAX_RADIUS};
use super::error::ValidationErrors;
use super::geometry::{
    distance_to_segment, horizontal_distance_to_segment, segment_samples, Point,
};
use serde::{Deserialize, Serialize};

/// A no-fly volume in the scenario's local frame (m).
///
/// A cylinder stands on the ground (it extends downwards without limit) up to
/// `top`, or without limit when `top` is absent: a tower, a building, or a
/// no-fly column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    Cylinder {
        /// Axis position [x, y].
        center: [f64; 2],
        #[schema(exclusive_minimum = 0.0, maximum = 1e6)]
        radius: f64,
        /// Absolute altitude of the flat top; `null` for an infinite column.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schema(minimum = -100000.0, maximum = 100000.0)]
        top: Option<f64>,
    },
    Sphere {
        center: [f64; 3],
        #[schema(exclusive_minimum = 0.0, maximum = 1e6)]
        radius: f64,
    },
}

impl Obstacle {
    pub fn radius(&self) -> f64 {
        match self {
            Obstacle::Cylinder { radius, .. } | Obstacle::Sphere { radius, .. } => *radius,
        }
    }

    /// Signed Euclidean distance from `p` to the obstacle's surface:
    /// positive outside, negative inside (then its magnitude is the depth to
    /// the nearest face).
    pub fn signed_clearance(&self, p: &Point) -> f64 {
        match *self {
            Obstacle::Cylinder {
                center,
                radius,
                top,
            } => {
                let radial =
                    ((p.x - center[0]).powi(2) + (p.y - center[1]).powi(2)).sqrt() - radius;
                match top {
                    None => radial,
                    Some(top) => {
                        let above = p.z - top;
                        if above <= 0.0 {
                            // Beside or inside: inside, the nearest face is the wall or the top.
                            if radial >= 0.0 {
                                radial
                            } else {
                                radial.max(above)
                            }
                        } else if radial <= 0.0 {
                            above
                        } else {
                            (radial * radial + above * above).sqrt()
                        }
                    }
                }
            }
            Obstacle::Sphere { center, radius } => {
                (p - Point::new(center[0], center[1], center[2])).norm() - radius
            }
        }
    }

    /// How deep `p` is inside the obstacle (0 outside).
    ///
    /// The paper writes the penalty as Σ max(0, d_i − r_i), which grows as the
    /// path moves *away* from an obstacle; the intended penalty, used here, is
    /// Σ max(0, r_i − d_i) with d_i measured to the obstacle's axis or centre
    /// (and, for a capped cylinder, the depth below its top).
    pub fn intrusion(&self, p: &Point) -> f64 {
        (-self.signed_clearance(p)).max(0.0)
    }

    /// Least signed clearance along the segment a → b (m; negative inside).
    ///
    /// Exact for spheres and open columns; a capped tower is sampled every
    /// `step / 4` metres along the segment (ends included).
    pub fn closest_approach(&self, a: &Point, b: &Point, step: f64) -> f64 {
        match *self {
            Obstacle::Cylinder {
                center,
                radius,
                top: None,
            } => horizontal_distance_to_segment((center[0], center[1]), a, b) - radius,
            Obstacle::Sphere { center, radius } => {
                distance_to_segment(&Point::new(center[0], center[1], center[2]), a, b) - radius
            }
            Obstacle::Cylinder { .. } => segment_samples(*a, *b, step / 4.0)
                .map(|(p, _)| self.signed_clearance(&p))
                .fold(f64::INFINITY, f64::min),
        }
    }

    pub(crate) fn validate(&self, pointer: &str, errors: &mut ValidationErrors) {
        let radius = self.radius();
        if errors.check_within(
            &format!("{pointer}/radius"),
            radius,
            f64::MIN,
            MAX_RADIUS,
            " m",
        ) && radius <= 0.0
        {
            errors.push(
                format!("{pointer}/radius"),
                format!("must be greater than 0 m, got {radius}"),
            );
        }
        match self {
            Obstacle::Cylinder { center, top, .. } => {
                for (i, c) in center.iter().enumerate() {
                    let at = format!("{pointer}/center/{i}");
                    errors.check_within(&at, *c, -MAX_COORDINATE, MAX_COORDINATE, " m");
                }
                if let Some(top) = top {
                    let at = format!("{pointer}/top");
                    errors.check_within(&at, *top, -MAX_ALTITUDE, MAX_ALTITUDE, " m");
                }
            }
            Obstacle::Sphere { center, .. } => {
                for (i, c) in center.iter().enumerate() {
                    let at = format!("{pointer}/center/{i}");
                    let max = if i == 2 { MAX_ALTITUDE } else { MAX_COORDINATE };
                    errors.check_within(&at, *c, -max, max, " m");
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tower() -> Obstacle {
        Obstacle::Cylinder {
            center: [0.0, 0.0],
            radius: 10.0,
            top: Some(100.0),
        }
    }

    #[test]
    fn cylinder_clearance_beside_above_and_inside() {
        let t = tower();
        assert!((t.signed_clearance(&Point::new(15.0, 0.0, 50.0)) - 5.0).abs() < 1e-12);
        assert!((t.signed_clearance(&Point::new(0.0, 0.0, 130.0)) - 30.0).abs() < 1e-12);
        // Diagonally above the rim: distance to the rim edge.
        assert!((t.signed_clearance(&Point::new(13.0, 0.0, 104.0)) - 5.0).abs() < 1e-12);
        // Inside: the nearest face is the wall (2 m) rather than the top (60 m).
        assert!((t.signed_clearance(&Point::new(8.0, 0.0, 40.0)) + 2.0).abs() < 1e-12);
        // Inside just under the top: the top is nearer.
        assert!((t.signed_clearance(&Point::new(0.0, 0.0, 99.0)) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn intrusion_is_zero_outside_and_grows_inwards() {
        let t = tower();
        assert_eq!(t.intrusion(&Point::new(10.5, 0.0, 50.0)), 0.0);
        let shallow = t.intrusion(&Point::new(9.0, 0.0, 50.0));
        let deep = t.intrusion(&Point::new(2.0, 0.0, 50.0));
        assert!((shallow - 1.0).abs() < 1e-12);
        assert!((deep - 8.0).abs() < 1e-12);
        let s = Obstacle::Sphere {
            center: [0.0, 0.0, 50.0],
            radius: 20.0,
        };
        assert_eq!(s.intrusion(&Point::new(0.0, 0.0, 71.0)), 0.0);
        assert!((s.intrusion(&Point::new(0.0, 0.0, 55.0)) - 15.0).abs() < 1e-12);
    }

    #[test]
    fn obstacles_parse_and_reject_unknown_fields() {
        let o: Obstacle =
            serde_json::from_str(r#"{"type":"cylinder","center":[1,2],"radius":3}"#).unwrap();
        assert_eq!(
            o,
            Obstacle::Cylinder {
                center: [1.0, 2.0],
                radius: 3.0,
                top: None
            }
        );
        assert!(serde_json::from_str::<Obstacle>(
            r#"{"type":"sphere","center":[1,2,3],"radius":3,"colour":"red"}"#
        )
        .is_err());
    }

    #[test]
    fn validation_names_negative_radius_and_nan() {
        let mut errors = ValidationErrors::default();
        Obstacle::Sphere {
            center: [f64::NAN, 0.0, 0.0],
            radius: -1.0,
        }
        .validate("/obstacles/3", &mut errors);
        let pointers: Vec<_> = errors.errors.iter().map(|e| e.pointer.as_str()).collect();
        assert_eq!(pointers, ["/obstacles/3/radius", "/obstacles/3/center/0"]);
    }
}
