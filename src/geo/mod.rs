//! Geo-referencing: from a DEM file's CRS to a metric local frame, and
//! between that frame and WGS 84 longitude/latitude.
//!
//! - `projection`: [`Projector`] (grid CRS ↔ WGS 84, via `proj4rs`).
//! - `frame`: building a terrain's [`GeoFrame`] from its file's CRS,
//!   and the rule that classifies a file's CRS (`frame::resolve`).
//! - `resample`: geographic grids onto the UTM zone of their centre.
//! - `scenario`: scenarios given in WGS 84 (start, goal, obstacles in
//!   longitude/latitude, altitudes AMSL or above ground) made local.
//!
//! [`georeference`] applies the rule to a freshly read DEM: projected grids
//! in metres are kept as they are, geographic grids are resampled onto UTM,
//! grids without a CRS stay local-only.

mod file;
mod frame;
mod projection;
mod resample;
mod scenario;

pub use file::load_dem_file;
pub use projection::{proj_for_epsg, Projector};
pub use scenario::{localize, wants_localizing};

use crate::terrain::{GeoFrame, GeoReference, Terrain, TerrainError};

/// A terrain ready for planning (metric x/y) and its geo-reference, if any.
#[derive(Debug)]
pub struct GeoTerrain {
    pub terrain: Terrain,
    pub frame: Option<GeoFrame>,
}

/// Applies the geo-referencing rule (module doc) to a DEM and its CRS;
/// a resampled grid has at most `max_cells` cells.
pub fn georeference(
    grid: Terrain,
    crs: &GeoReference,
    max_cells: usize,
) -> Result<GeoTerrain, TerrainError> {
    match frame::resolve(crs)? {
        frame::Resolved::Local => Ok(GeoTerrain {
            terrain: grid,
            frame: None,
        }),
        frame::Resolved::Metric(proj) => {
            let frame = frame::metric_frame(&grid, crs, proj, None)?;
            Ok(GeoTerrain {
                terrain: grid,
                frame: Some(frame),
            })
        }
        frame::Resolved::Geographic(source_proj) => {
            let r = resample::to_utm(&grid, &source_proj, max_cells)?;
            let from = format!(
                "{} (geographic, cell {}°), resampled onto the UTM zone of its centre",
                crs.description,
                grid.cell_size()
            );
            let frame = frame::metric_frame(&r.terrain, &r.crs, r.proj, Some(from))?;
            Ok(GeoTerrain {
                terrain: r.terrain,
                frame: Some(frame),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{flat, TerrainError};

    #[test]
    fn the_rule_by_kind_of_crs() {
        let grid = || flat(11, 11, 10.0, 5.0).expect("flat");
        // No CRS: local-only, unchanged.
        let t = georeference(grid(), &GeoReference::unknown("none"), 1000).expect("local");
        assert!(t.frame.is_none());
        // A metric EPSG code the readers do not build themselves (Web Mercator).
        let t = georeference(grid(), &GeoReference::from_epsg(3857), 1000).expect("metric");
        let frame = t.frame.expect("frame");
        assert!(frame.proj.contains("+proj=merc"), "{}", frame.proj);
        assert_eq!((frame.epsg, frame.units.as_str()), (Some(3857), "metre"));
        // Feet are refused (NAD83 / California zone 3, US survey feet).
        let e = georeference(grid(), &GeoReference::from_epsg(2227), 1000).unwrap_err();
        assert!(matches!(e, TerrainError::Unsupported { .. }), "{e}");
        // An EPSG code outside the database.
        let e = georeference(grid(), &GeoReference::from_epsg(1), 1000).unwrap_err();
        assert!(e.to_string().contains("EPSG:1"), "{e}");
    }

    #[test]
    fn frames_survive_a_serde_round_trip() {
        let t = georeference(
            flat(11, 11, 10.0, 5.0).expect("flat"),
            &GeoReference::from_epsg(32616),
            1000,
        )
        .expect("utm");
        let frame = t.frame.expect("frame");
        let text = serde_json::to_string(&frame).expect("json");
        let back: GeoFrame = serde_json::from_str(&text).expect("parse");
        assert_eq!(back, frame);
    }
}
