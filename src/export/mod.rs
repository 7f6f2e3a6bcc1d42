//! Mission exports of a planned path: GeoJSON, QGroundControl `.plan`, KML
//! and CSV.
//!
//! [`Mission`] gathers what every writer needs from a job's result: the
//! points in local metres, their WGS 84 longitude/latitude when the terrain
//! is geo-referenced, the ground under them, and the cost breakdown,
//! metrics, algorithm and seed. Heights are absolute as the planner uses
//! them: above mean sea level as the DEM gives them (orthometric, see
//! [`crate::terrain::HEIGHT_REFERENCE`]), never ellipsoidal.

mod csv;
mod geojson;
mod kml;
mod qgc;

use serde::Deserialize;
use serde_json::Value;

use crate::planning::PlanResult;
use crate::terrain::GeoFrame;
use crate::terrain::{Terrain, TerrainError};

/// `?format=` of `GET /v1/jobs/{id}/path` and `ridgeline plan --format`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum ExportFormat {
    /// The service's JSON path document (default).
    #[default]
    Json,
    /// RFC 7946 FeatureCollection: the LineString and one Point per waypoint.
    Geojson,
    /// QGroundControl `.plan` (mission of MAV_CMD_NAV_WAYPOINT items, AMSL).
    Qgc,
    /// KML 2.2 LineString and Points, `altitudeMode` absolute.
    Kml,
    /// CSV: local x, y, z and, when geo-referenced, lon, lat, alt.
    Csv,
}

impl ExportFormat {
    /// Every format name, as `?format=` spells it.
    pub const NAMES: [&'static str; 5] = ["json", "geojson", "qgc", "kml", "csv"];

    /// The format named `name` (as `?format=` spells it).
    pub fn from_name(name: &str) -> Option<ExportFormat> {
        match name {
            "json" => Some(ExportFormat::Json),
            "geojson" => Some(ExportFormat::Geojson),
            "qgc" => Some(ExportFormat::Qgc),
            "kml" => Some(ExportFormat::Kml),
            "csv" => Some(ExportFormat::Csv),
            _ => None,
        }
    }

    /// True for the formats that are meaningless without longitude/latitude.
    pub fn needs_wgs84(self) -> bool {
        matches!(
            self,
            ExportFormat::Geojson | ExportFormat::Qgc | ExportFormat::Kml
        )
    }

    /// The `Content-Type` of the format.
    pub fn content_type(self) -> &'static str {
        match self {
            ExportFormat::Json => "application/json",
            ExportFormat::Geojson => "application/geo+json",
            ExportFormat::Qgc => "application/json",
            ExportFormat::Kml => "application/vnd.google-earth.kml+xml",
            ExportFormat::Csv => "text/csv; charset=utf-8; header=present",
        }
    }

    /// The name `?format=` spells.
    pub fn extension_name(self) -> &'static str {
        match self {
            ExportFormat::Json => "json",
            ExportFormat::Geojson => "geojson",
            ExportFormat::Qgc => "qgc",
            ExportFormat::Kml => "kml",
            ExportFormat::Csv => "csv",
        }
    }

    /// The file name extension of a download.
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Json => "json",
            ExportFormat::Geojson => "geojson",
            ExportFormat::Qgc => "plan",
            ExportFormat::Kml => "kml",
            ExportFormat::Csv => "csv",
        }
    }
}

/// One point of the path.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionPoint {
    /// `start`, `waypoint` or `goal`.
    pub role: &'static str,
    /// Local [x, y, z] (metres; z absolute, AMSL for a geo-referenced terrain).
    pub local: [f64; 3],
    /// WGS 84 [longitude, latitude] (degrees), when geo-referenced.
    pub lonlat: Option<[f64; 2]>,
    /// Ground height under the point (metres, the DEM's), when the terrain is known.
    pub ground: Option<f64>,
}

/// A planned path with everything the writers print.
#[derive(Clone, Debug)]
pub struct Mission {
    pub job: String,
    pub algorithm: String,
    /// The algorithm with its parameters, as JSON.
    pub algorithm_spec: Value,
    pub seed: u64,
    pub feasible: bool,
    /// The cost breakdown (terms, cost, penalty, total), as JSON.
    pub cost: Value,
    /// The path metrics, as JSON.
    pub metrics: Value,
    /// Mean speed along the path (m/s), from its length and flight time.
    pub mean_speed: Option<f64>,
    pub points: Vec<MissionPoint>,
    /// The terrain's geo-reference, when it has one.
    pub frame: Option<GeoFrame>,
}

impl Mission {
    /// The mission of `result` (a job's) over `terrain` with its `frame`
    /// (either may be unknown, e.g. after the terrain was deleted).
    pub fn new(
        job: &str,
        result: &PlanResult,
        terrain: Option<&Terrain>,
        frame: Option<&GeoFrame>,
    ) -> Result<Mission, TerrainError> {
        let projector = frame.map(GeoFrame::projector).transpose()?;
        let last = result.path.len().saturating_sub(1);
        let points = result
            .path
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let lonlat = match &projector {
                    Some(pr) => Some(pr.to_wgs84(p[0], p[1]).map(|(lon, lat)| [lon, lat])?),
                    None => None,
                };
                Ok(MissionPoint {
                    role: match i {
                        0 => "start",
                        i if i == last => "goal",
                        _ => "waypoint",
                    },
                    local: *p,
                    lonlat,
                    ground: terrain.map(|t| t.height_at(p[0], p[1])),
                })
            })
            .collect::<Result<Vec<_>, TerrainError>>()?;
        let m = &result.report.metrics;
        let mean_speed = (m.flight_time_s > 0.0)
            .then(|| m.length_m / m.flight_time_s)
            .filter(|v| v.is_finite() && *v > 0.0);
        Ok(Mission {
            job: job.to_string(),
            algorithm: result.algorithm.name().to_string(),
            algorithm_spec: serde_json::to_value(&result.algorithm).unwrap_or(Value::Null),
            seed: result.seed,
            feasible: result.report.feasibility.feasible,
            cost: serde_json::to_value(&result.report.breakdown).unwrap_or(Value::Null),
            metrics: serde_json::to_value(&result.report.metrics).unwrap_or(Value::Null),
            mean_speed,
            points,
            frame: frame.cloned(),
        })
    }

    /// The points' WGS 84 [lon, lat, alt AMSL], when every point has one.
    pub fn wgs84(&self) -> Option<Vec<[f64; 3]>> {
        self.points
            .iter()
            .map(|p| p.lonlat.map(|[lon, lat]| [lon, lat, p.local[2]]))
            .collect()
    }

    /// The file in `format`; `None` for [`ExportFormat::Json`] (the API's own
    /// document) and for the formats that need WGS 84 when there is none.
    pub fn render(&self, format: ExportFormat) -> Option<String> {
        match format {
            ExportFormat::Json => None,
            ExportFormat::Geojson => geojson::write(self),
            ExportFormat::Qgc => qgc::write(self),
            ExportFormat::Kml => kml::write(self),
            ExportFormat::Csv => Some(csv::write(self)),
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;

    /// A three-point mission near Christmas Island, with or without lon/lat.
    pub fn mission(geo: bool) -> Mission {
        let ll = |lon: f64, lat: f64| geo.then_some([lon, lat]);
        Mission {
            job: "job-7".into(),
            algorithm: "nqsma".into(),
            algorithm_spec: serde_json::json!({"name": "nqsma"}),
            seed: 3,
            feasible: true,
            cost: serde_json::json!({"total": 12.5}),
            metrics: serde_json::json!({"length_m": 1000.0}),
            mean_speed: Some(12.0),
            points: vec![
                MissionPoint {
                    role: "start",
                    local: [1.0, 2.0, 100.0],
                    lonlat: ll(105.6, -10.5),
                    ground: Some(90.0),
                },
                MissionPoint {
                    role: "waypoint",
                    local: [3.0, 4.0, 150.5],
                    lonlat: ll(105.61, -10.49),
                    ground: Some(95.0),
                },
                MissionPoint {
                    role: "goal",
                    local: [5.0, 6.0, 120.0],
                    lonlat: ll(105.62, -10.48),
                    ground: None,
                },
            ],
            frame: None,
        }
    }
}
