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
//! in metres whose scale is within [`MAX_SCALE_ERROR`] of 1 are kept as they
//! are; geographic grids and projected grids whose scale is further off
//! (Web Mercator: 1.52 at 49° N; a non-conformal projection far from its
//! standard lines) are resampled onto UTM; grids without a CRS stay
//! local-only. Non-square pixels are resampled onto square cells (of
//! their own CRS when that is kept).

mod file;
mod frame;
mod projection;
mod resample;
mod scenario;

pub use file::load_dem_file;
pub use frame::MAX_SCALE_ERROR;
pub use projection::{proj_for_epsg, Projector};
pub use scenario::{localize, wants_localizing};

use crate::terrain::{GeoFrame, GeoReference, Terrain, TerrainError};
use resample::{resample, Source, Target};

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
    let row_spacing = crs.row_spacing;
    let pixels = || match row_spacing {
        Some(dy) => format!("{} x {dy}", grid.cell_size()),
        None => format!("{}", grid.cell_size()),
    };
    let grown = |r: &resample::Resampled| match r.grown_from {
        Some(fine) => format!(
            "; cell {:.3} m, grown from {fine:.3} m to fit max_dem_cells = {max_cells}",
            r.terrain.cell_size()
        ),
        None => String::new(),
    };
    match frame::resolve(crs)? {
        frame::Resolved::Local => match row_spacing {
            None => Ok(GeoTerrain {
                terrain: grid,
                frame: None,
            }),
            Some(_) => {
                let source = Source {
                    grid: &grid,
                    proj: None,
                    row_spacing,
                };
                let r = resample(&source, Target::Same, max_cells)?;
                Ok(GeoTerrain {
                    terrain: r.terrain,
                    frame: None,
                })
            }
        },
        frame::Resolved::Metric(proj) => {
            let projector = Projector::new(&proj)?;
            let scale = frame::worst_scale(&grid, row_spacing, &projector)?;
            let source = Source {
                grid: &grid,
                proj: Some(&proj),
                row_spacing,
            };
            if (scale - 1.0).abs() <= MAX_SCALE_ERROR {
                if row_spacing.is_none() {
                    let frame = frame::metric_frame(&grid, crs, proj, None)?;
                    return Ok(GeoTerrain {
                        terrain: grid,
                        frame: Some(frame),
                    });
                }
                let r = resample(&source, Target::Same, max_cells)?;
                let from = format!(
                    "{} (pixels {} m), resampled onto square cells{}",
                    crs.description,
                    pixels(),
                    grown(&r)
                );
                let frame = frame::metric_frame(&r.terrain, crs, proj.clone(), Some(from))?;
                return Ok(GeoTerrain {
                    terrain: r.terrain,
                    frame: Some(frame),
                });
            }
            let r = resample(&source, Target::Utm, max_cells)?;
            let from = format!(
                "{} (projected, pixels {} m, but a metre of it is {scale:.4} m on the ground \
                 somewhere on the grid), resampled onto the UTM zone of its centre{}",
                crs.description,
                pixels(),
                grown(&r)
            );
            utm_terrain(r, from)
        }
        frame::Resolved::Geographic(source_proj) => {
            let source = Source {
                grid: &grid,
                proj: Some(&source_proj),
                row_spacing,
            };
            let r = resample(&source, Target::Utm, max_cells)?;
            let from = format!(
                "{} (geographic, cell {}°), resampled onto the UTM zone of its centre{}",
                crs.description,
                pixels(),
                grown(&r)
            );
            utm_terrain(r, from)
        }
    }
}

/// Crops a freshly read DEM to `bbox` = west, south, east, north, given in
/// WGS 84 degrees (`in_wgs84`) or in the file's own CRS, before the rule
/// above: a WGS 84 box is mapped into the file's CRS (its outline sampled
/// at 9 points an edge) and its envelope kept. The crop keeps every sample
/// needed to interpolate inside the box.
pub fn crop(
    grid: &Terrain,
    crs: &GeoReference,
    bbox: [f64; 4],
    in_wgs84: bool,
) -> Result<Terrain, TerrainError> {
    let [w, s, e, n] = bbox;
    let (x0, y0, x1, y1) = if in_wgs84 {
        let proj = match frame::resolve(crs)? {
            frame::Resolved::Local => {
                return Err(TerrainError::Field {
                    field: "bbox",
                    message: "a WGS 84 box needs a DEM with a CRS; give bbox_crs=file for \
                              the grid's own coordinates"
                        .into(),
                })
            }
            frame::Resolved::Metric(p) | frame::Resolved::Geographic(p) => p,
        };
        let projector = Projector::new(&proj)?;
        let mut env = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for i in 0..=8 {
            let t = f64::from(i) / 8.0;
            let (lon, lat) = (w + t * (e - w), s + t * (n - s));
            for (a, b) in [(lon, s), (lon, n), (w, lat), (e, lat)] {
                let (x, y) = projector.from_wgs84(a, b)?;
                env = [env[0].min(x), env[1].min(y), env[2].max(x), env[3].max(y)];
            }
        }
        (env[0], env[1], env[2], env[3])
    } else {
        (w, s, e, n)
    };
    // A grid with non-square pixels keeps its rows `cell` apart (see
    // `GeoReference::row_spacing`): the box's y in grid terms.
    let oy = grid.origin().1;
    let squash = |y: f64| match crs.row_spacing {
        Some(dy) => oy + (y - oy) * grid.cell_size() / dy,
        None => y,
    };
    grid.crop(x0, squash(y0), x1, squash(y1))
}

fn utm_terrain(r: resample::Resampled, from: String) -> Result<GeoTerrain, TerrainError> {
    let (crs, proj) = match (r.crs, r.proj) {
        (Some(crs), Some(proj)) => (crs, proj),
        _ => return Err(TerrainError::Crs("resampling onto UTM lost its CRS".into())),
    };
    let frame = frame::metric_frame(&r.terrain, &crs, proj, Some(from))?;
    Ok(GeoTerrain {
        terrain: r.terrain,
        frame: Some(frame),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{flat, TerrainError};

    /// The input the `wkt` fuzz target found: a Transverse Mercator with a
    /// central meridian of 10^101 degrees. Its grid is resampled (its scale
    /// is wild) and the inverse longitude overflowed the UTM zone.
    #[test]
    fn a_wild_projection_is_refused_not_a_panic() {
        let text = include_str!("../../fuzz/seeds/wkt/regression-utm-zone-overflow");
        let crs = GeoReference::from_wkt(text).expect("well-formed WKT");
        let grid = Terrain::new("t", 11, 11, 10.0, (500_000.0, 5_000_000.0), vec![5.0; 121])
            .expect("grid");
        if let Ok(geo) = georeference(grid, &crs, 10_000) {
            assert!(geo.terrain.extent().x_max.is_finite());
        }
    }

    #[test]
    fn the_rule_by_kind_of_crs() {
        let grid = || flat(11, 11, 10.0, 5.0).expect("flat");
        // No CRS: local-only, unchanged.
        let t = georeference(grid(), &GeoReference::unknown("none"), 1000).expect("local");
        assert!(t.frame.is_none());
        // A metric EPSG code the readers do not build themselves, scale ~1
        // (ETRS89 / LAEA Europe, near its centre at 52° N, 10° E).
        let at = |cell: f64, origin: (f64, f64)| {
            Terrain::new("t", 11, 11, cell, origin, vec![5.0; 121]).expect("grid")
        };
        let t = georeference(
            at(10.0, (4_321_000.0, 3_210_000.0)),
            &GeoReference::from_epsg(3035),
            1000,
        )
        .expect("metric");
        let frame = t.frame.expect("frame");
        assert!(frame.proj.contains("+proj=laea"), "{}", frame.proj);
        assert_eq!((frame.epsg, frame.resampled_from), (Some(3035), None));
        // Web Mercator is metric too, but 1.52 m of it is one ground metre at
        // 49° N: resampled onto UTM, never planned on as metres.
        let merc = at(100.0, (667_917.0, 6_274_861.0));
        let t = georeference(merc, &GeoReference::from_epsg(3857), 1000).expect("merc");
        let frame = t.frame.expect("frame");
        assert_eq!(frame.epsg, Some(32632));
        assert!(
            frame
                .resampled_from
                .as_deref()
                .is_some_and(|s| s.contains("EPSG:3857")),
            "{frame:?}"
        );
        // 100 m of Mercator at 49° N is 100 cos 49° = 65.6 m on the ground.
        assert!(
            (t.terrain.cell_size() - 65.6).abs() < 0.3,
            "{}",
            t.terrain.cell_size()
        );
        // Feet are refused (NAD83 / California zone 3, US survey feet).
        let e = georeference(grid(), &GeoReference::from_epsg(2227), 1000).unwrap_err();
        assert!(matches!(e, TerrainError::Unsupported { .. }), "{e}");
        // An EPSG code outside the database.
        let e = georeference(grid(), &GeoReference::from_epsg(1), 1000).unwrap_err();
        assert!(e.to_string().contains("EPSG:1"), "{e}");
    }

    #[test]
    fn an_albers_prj_far_from_scale_one_is_resampled_where_snyder_puts_it() {
        // Snyder (1987), Map Projections: A Working Manual, Albers on the
        // Clarke 1866 ellipsoid, φ1 29.5°, φ2 45.5°, φ0 23°, λ0 96° W:
        // (35° N, 75° W) is x = 1,885,472.7 m, y = 1,535,925.0 m. The scale
        // there is about 0.99 east-west (1.01 north-south): resampled.
        let prj = r#"PROJCS["snyder_albers",GEOGCS["GCS_Clarke_1866",DATUM["D_Clarke_1866",SPHEROID["Clarke_1866",6378206.4,294.9786982]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Albers"],PARAMETER["False_Easting",0.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-96.0],PARAMETER["Standard_Parallel_1",29.5],PARAMETER["Standard_Parallel_2",45.5],PARAMETER["Latitude_Of_Origin",23.0],UNIT["Meter",1.0]]"#;
        let crs = GeoReference::from_wkt(prj).expect("wkt");
        let (x, y) = (1_885_472.7, 1_535_925.0);
        // 21 x 21 samples of 100 m centred on the example point.
        let grid = Terrain::new("a", 21, 21, 100.0, (x - 1000.0, y - 1000.0), vec![7.0; 441])
            .expect("grid");
        let t = georeference(grid, &crs, 100_000).expect("albers");
        let frame = t.frame.expect("frame");
        assert_eq!(frame.epsg, Some(32618), "75° W is UTM zone 18");
        assert!(frame.resampled_from.is_some(), "{frame:?}");
        // The example point is the centre of the resampled grid.
        let (ux, uy) = frame.projector().unwrap().from_wgs84(-75.0, 35.0).unwrap();
        let e = t.terrain.extent();
        let (cx, cy) = ((e.x_min + e.x_max) / 2.0, (e.y_min + e.y_max) / 2.0);
        assert!(
            (ux - cx).abs() < 60.0 && (uy - cy).abs() < 60.0,
            "({ux}, {uy}) vs ({cx}, {cy})"
        );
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
