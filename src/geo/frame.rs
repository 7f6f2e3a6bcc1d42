//! The geo-reference of a stored terrain: which CRS its local x/y are in,
//! how to reach WGS 84 from there, and where it lies on the globe.
//!
//! # The local frame
//! A terrain's local coordinates ARE the easting/northing of its metric CRS
//! (no shift, no rotation): a projected grid in metres (UTM, MGA, ...) is
//! used exactly as its file gives it, so a path's local `[x, y]` can be
//! read off any map in that CRS. A geographic grid (degrees) is first
//! resampled onto the UTM zone of its centre ([`super::resample`]) and the
//! local frame is that UTM zone. Heights are never converted: they stay
//! what the DEM gives (orthometric, e.g. above the EGM96 geoid for SRTM).

use super::projection::{is_geographic, is_metric, proj_for_epsg, Projector};
use crate::terrain::{
    CrsKind, GeoFrame, GeoReference, LinearUnit, Terrain, TerrainError, HEIGHT_REFERENCE,
};

// The frame is terrain data; converting with it is geo's.
impl GeoFrame {
    /// A converter between the local frame and WGS 84.
    pub fn projector(&self) -> Result<Projector, TerrainError> {
        Projector::new(&self.proj)
    }
}

/// The PROJ string of a CRS read from a file: built from its parameters,
/// or looked up by its (implied) EPSG code.
pub fn proj_string(crs: &GeoReference) -> Result<String, TerrainError> {
    if let Some(p) = crs.proj_string() {
        return Ok(p);
    }
    let code = crs.implied_epsg().ok_or_else(|| {
        TerrainError::Crs(format!(
            "cannot build a projection for {:?}: no EPSG code and not a UTM or geographic system the readers know",
            crs.description
        ))
    })?;
    proj_for_epsg(code)
        .map(str::to_string)
        .ok_or_else(|| TerrainError::Crs(format!("EPSG:{code} is not in the CRS database")))
}

/// What a DEM's grid coordinates are, once its CRS is resolved.
#[derive(Debug)]
pub enum Resolved {
    /// No CRS: a local-only terrain (x/y in metres by assumption).
    Local,
    /// A projected CRS in metres, with its PROJ string.
    Metric(String),
    /// A geographic CRS (degrees), with its PROJ string.
    Geographic(String),
}

/// Classifies a file's CRS. Projected systems in other units than metres
/// (feet, ...) are refused: planning needs metres on all three axes.
pub fn resolve(crs: &GeoReference) -> Result<Resolved, TerrainError> {
    if crs.kind == CrsKind::Unknown && crs.epsg.is_none() {
        return Ok(Resolved::Local);
    }
    let proj = proj_string(crs)?;
    if is_geographic(&proj) {
        return Ok(Resolved::Geographic(proj));
    }
    if crs.units == LinearUnit::Metre || (crs.units == LinearUnit::Unknown && is_metric(&proj)) {
        Ok(Resolved::Metric(proj))
    } else {
        Err(TerrainError::Unsupported {
            format: "CRS",
            message: format!(
                "{} is not in metres; only metric projected grids and geographic grids are supported",
                crs.description
            ),
        })
    }
}

/// Largest departure from 1 of a projected grid's scale (map metres per
/// ground metre, east-west or north-south) for it to be planned on as it is:
/// 0.5 %. UTM stays within 0.1 % inside its zone, national conformal grids
/// (Lambert 93, State Plane) within 0.05 %; Web Mercator is 1.52 at 49° N.
pub const MAX_SCALE_ERROR: f64 = 0.005;

/// The map scale (CRS metres per ground metre, east-west or north-south)
/// furthest from 1 at the centre and the corners of a projected grid,
/// from one-cell steps measured on the WGS 84 ellipsoid. `row_spacing` is
/// the rows' true spacing when the pixels are not square.
pub fn worst_scale(
    grid: &Terrain,
    row_spacing: Option<f64>,
    projector: &Projector,
) -> Result<f64, TerrainError> {
    const A: f64 = 6_378_137.0;
    const F: f64 = 1.0 / 298.257_223_563;
    let e2 = F * (2.0 - F);
    let e = grid.extent();
    let dx = grid.cell_size();
    let dy = row_spacing.unwrap_or(dx);
    let y_max = e.y_min + (e.y_max - e.y_min) * dy / dx;
    // Ground length of a small step between two longitudes/latitudes:
    // radii of curvature in the meridian (M) and the prime vertical (N).
    let ground = |(lon0, lat0): (f64, f64), (lon1, lat1): (f64, f64)| {
        let phi = ((lat0 + lat1) / 2.0).to_radians();
        let w = (1.0 - e2 * phi.sin().powi(2)).sqrt();
        let (m, n) = (A * (1.0 - e2) / w.powi(3), A / w);
        let east = n * phi.cos() * (lon1 - lon0).to_radians();
        let north = m * (lat1 - lat0).to_radians();
        east.hypot(north)
    };
    let mut worst: f64 = 1.0;
    let (xc, yc) = ((e.x_min + e.x_max) / 2.0, (e.y_min + y_max) / 2.0);
    for (x, y) in [
        (xc, yc),
        (e.x_min, e.y_min),
        (e.x_max, e.y_min),
        (e.x_min, y_max - dy),
        (e.x_max - dx, y_max - dy),
    ] {
        let here = projector.to_wgs84(x, y)?;
        let east = projector.to_wgs84(x + dx, y)?;
        let north = projector.to_wgs84(x, y + dy)?;
        for (step, there) in [(dx, east), (dy, north)] {
            let scale = step / ground(here, there);
            if !scale.is_finite() {
                return Err(TerrainError::Crs(format!(
                    "cannot measure the scale of the projection at ({x}, {y})"
                )));
            }
            if (scale - 1.0).abs() > (worst - 1.0).abs() {
                worst = scale;
            }
        }
    }
    Ok(worst)
}

/// The frame of a metric grid: its CRS and WGS 84 bounding box (from 8
/// points per edge of the extent).
pub fn metric_frame(
    grid: &Terrain,
    crs: &GeoReference,
    proj: String,
    resampled_from: Option<String>,
) -> Result<GeoFrame, TerrainError> {
    let projector = Projector::new(&proj)?;
    let e = grid.extent();
    let mut bbox = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    const STEPS: usize = 8;
    for i in 0..=STEPS {
        let t = i as f64 / STEPS as f64;
        let x = e.x_min + t * (e.x_max - e.x_min);
        let y = e.y_min + t * (e.y_max - e.y_min);
        for (px, py) in [(x, e.y_min), (x, e.y_max), (e.x_min, y), (e.x_max, y)] {
            let (lon, lat) = projector.to_wgs84(px, py)?;
            bbox = [
                bbox[0].min(lon),
                bbox[1].min(lat),
                bbox[2].max(lon),
                bbox[3].max(lat),
            ];
        }
    }
    Ok(GeoFrame {
        epsg: crs.implied_epsg(),
        name: crs.description.clone(),
        proj,
        units: "metre".into(),
        bbox_wgs84: bbox,
        resampled_from,
        height_reference: HEIGHT_REFERENCE.into(),
    })
}
