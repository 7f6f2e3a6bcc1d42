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
