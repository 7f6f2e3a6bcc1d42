//! Grids that cannot be planned on as they are, onto square metric cells:
//! geographic (degree) grids and projected grids whose scale is far from 1
//! (Web Mercator, ...) onto the UTM zone of the grid's centre; grids with
//! non-square pixels onto square cells of their own CRS.
//!
//! # The rule
//! - Target CRS: WGS 84 / UTM zone `floor((lon_c + 180) / 6) + 1` of the
//!   centre longitude `lon_c`, north or south by the centre latitude
//!   (EPSG 326zz / 327zz); or the source's own CRS ([`Target::Same`]). The
//!   source datum is honoured by the projection (e.g. GDA94 via its
//!   `+towgs84`).
//! - Cell size: the finer of the source cell's east-west and north-south
//!   lengths at the centre, measured in the target CRS, so no source detail
//!   is lost along either axis. When that grid would have more than the
//!   cell limit, the cell grows just enough to fit, up to the coarser of the
//!   two lengths (beyond that the grid is refused): a 1″ SRTM tile at 60° N
//!   has 15 × 31 m cells and would need 26 M cells of 15 m.
//! - Extent: the largest axis-aligned rectangle whose edges stay inside the
//!   source outline mapped into the target (each edge sampled at 33 points),
//!   so that every new sample lies over source data.
//! - Heights: each new sample is the source's bilinear height at the
//!   sample's source coordinates (mapped exactly every [`KNOT_STEP`]
//!   columns, linearly between). Heights themselves are unchanged (metres,
//!   as the DEM gives them).
//! - The new grid's cells are checked against the cell limit before any is
//!   allocated.

use super::projection::Projector;
use crate::terrain::{GeoReference, Terrain, TerrainError, MAX_CELLS_HARD};

/// Points sampled along each edge of the source outline.
const EDGE_SAMPLES: usize = 33;

/// Columns between exactly mapped samples of a row; the samples between
/// are interpolated linearly. The mapping is smooth: over 16 cells of 30 m
/// its curvature moves a sample by about (480 m)² / (8 R) < 5 mm, and it
/// saves 15 of 16 projections of a 16 M-cell resampling.
const KNOT_STEP: usize = 16;

/// The UTM zone (1–60) and hemisphere of a longitude/latitude. Clamped in
/// floating point: a wild projection's inverse can give a longitude far
/// outside ±180°, whose integer zone would overflow (found by fuzzing).
pub fn utm_zone_of(lon: f64, lat: f64) -> (u8, bool) {
    let zone = ((lon + 180.0) / 6.0).floor() + 1.0;
    let zone = if zone.is_nan() {
        1
    } else {
        zone.clamp(1.0, 60.0) as u8
    };
    (zone, lat < 0.0)
}

/// What the resampled grid is in.
pub enum Target {
    /// The UTM zone of the grid's centre (WGS 84).
    Utm,
    /// The source's own CRS (only the cells change).
    Same,
}

/// The grid to resample: its heights, the CRS of its coordinates (`None`:
/// a local frame, metres by assumption) and its rows' true spacing when its
/// pixels are not square ([`GeoReference::row_spacing`]).
pub struct Source<'a> {
    pub grid: &'a Terrain,
    pub proj: Option<&'a str>,
    pub row_spacing: Option<f64>,
}

/// A resampled grid, with its CRS when it changed (UTM).
pub struct Resampled {
    pub terrain: Terrain,
    pub crs: Option<GeoReference>,
    pub proj: Option<String>,
    /// The cell the rule wanted, when it had to grow to fit the limit.
    pub grown_from: Option<f64>,
}

/// Source ↔ target coordinates, through WGS 84 when the CRS changes.
struct Mapping {
    source: Option<Projector>,
    target: Option<Projector>,
}

impl Mapping {
    fn forward(&self, x: f64, y: f64) -> Result<(f64, f64), TerrainError> {
        match (&self.source, &self.target) {
            (Some(s), Some(t)) => {
                let (lon, lat) = s.to_wgs84(x, y)?;
                t.from_wgs84(lon, lat)
            }
            _ => Ok((x, y)),
        }
    }

    fn inverse(&self, x: f64, y: f64) -> Result<(f64, f64), TerrainError> {
        match (&self.source, &self.target) {
            (Some(s), Some(t)) => {
                let (lon, lat) = t.to_wgs84(x, y)?;
                s.from_wgs84(lon, lat)
            }
            _ => Ok((x, y)),
        }
    }
}

/// Resamples `source` onto `target` by the rule in the module doc; at most
/// `max_cells` cells.
pub fn resample(
    source: &Source<'_>,
    target: Target,
    max_cells: usize,
) -> Result<Resampled, TerrainError> {
    let grid = source.grid;
    let e = grid.extent();
    let dx = grid.cell_size();
    let dy = source.row_spacing.unwrap_or(dx);
    // The grid keeps rows `dx` apart; the CRS has them `dy` apart.
    let (y0, stretch) = (e.y_min, dy / dx);
    let src_y_max = y0 + (e.y_max - y0) * stretch;
    let (sx_c, sy_c) = ((e.x_min + e.x_max) / 2.0, (y0 + src_y_max) / 2.0);
    let source_projector = source.proj.map(Projector::new).transpose()?;
    let (mapping, crs, proj) = match target {
        Target::Same => (
            Mapping {
                source: None,
                target: None,
            },
            None,
            source.proj.map(str::to_string),
        ),
        Target::Utm => {
            let from = source_projector.ok_or_else(|| {
                TerrainError::Crs("a grid without a CRS cannot be put onto UTM".into())
            })?;
            let (lon_c, lat_c) = from.to_wgs84(sx_c, sy_c)?;
            if !(-84.0..=84.0).contains(&lat_c) || !(-180.0..=180.0).contains(&lon_c) {
                return Err(TerrainError::Unsupported {
                    format: "CRS",
                    message: format!(
                        "a grid centred at ({lon_c:.4}, {lat_c:.4}) is outside the UTM latitudes (84°S–84°N) or longitudes (±180°)"
                    ),
                });
            }
            let (zone, south) = utm_zone_of(lon_c, lat_c);
            let code = if south { 32700 } else { 32600 } + u32::from(zone);
            let proj = format!(
                "+proj=utm +zone={zone}{} +datum=WGS84 +units=m +no_defs",
                if south { " +south" } else { "" }
            );
            let to = Projector::new(&proj)?;
            (
                Mapping {
                    source: Some(from),
                    target: Some(to),
                },
                Some(GeoReference::from_epsg(code)),
                Some(proj),
            )
        }
    };
    let (cx, cy) = mapping.forward(sx_c, sy_c)?;
    let (ex, ey) = mapping.forward(sx_c + dx, sy_c)?;
    let (nx, ny) = mapping.forward(sx_c, sy_c + dy)?;
    let (along_x, along_y) = ((ex - cx).hypot(ey - cy), (nx - cx).hypot(ny - cy));
    let (fine, coarse) = (along_x.min(along_y), along_x.max(along_y));
    if !(fine.is_finite() && fine > 0.0) {
        return Err(TerrainError::InvalidGrid(format!(
            "cannot derive a metric cell size from the cell {dx} x {dy}"
        )));
    }
    // Inscribed rectangle: the innermost x of the west/east edges and y of
    // the south/north edges.
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
    );
    for i in 0..EDGE_SAMPLES {
        let t = i as f64 / (EDGE_SAMPLES - 1) as f64;
        let sx = e.x_min + t * (e.x_max - e.x_min);
        let sy = y0 + t * (src_y_max - y0);
        x_lo = x_lo.max(mapping.forward(e.x_min, sy)?.0);
        x_hi = x_hi.min(mapping.forward(e.x_max, sy)?.0);
        y_lo = y_lo.max(mapping.forward(sx, y0)?.1);
        y_hi = y_hi.min(mapping.forward(sx, src_y_max)?.1);
    }
    let count = |cell: f64| {
        let span = |lo: f64, hi: f64| ((hi - lo) / cell + 1e-9).floor() + 1.0;
        (span(x_lo, x_hi), span(y_lo, y_hi))
    };
    let limit = max_cells.min(MAX_CELLS_HARD);
    let (mut cell, mut grown_from) = (fine, None);
    let (mut cols, mut rows) = count(cell);
    if !(cols >= 2.0 && rows >= 2.0) {
        return Err(TerrainError::InvalidGrid(
            "the grid is too small to resample onto square metric cells".into(),
        ));
    }
    if cols * rows > limit as f64 {
        // Grow the cell to fit: first by the area ratio, then by 0.1 % steps
        // (the floors make the count a step function of the cell).
        let wanted = cols * rows;
        let mut grown = fine * (wanted / limit as f64).sqrt();
        while count(grown).0 * count(grown).1 > limit as f64 && grown <= coarse {
            grown *= 1.001;
        }
        if grown > coarse * (1.0 + 1e-9) {
            return Err(TerrainError::TooManyCells {
                cells: wanted as u128,
                limit,
            });
        }
        (cell, grown_from) = (grown, Some(fine));
        (cols, rows) = count(cell);
    }
    let (cols, rows) = (cols as usize, rows as usize);
    // Centre the sample lattice in the rectangle.
    let x0 = x_lo + ((x_hi - x_lo) - (cols - 1) as f64 * cell) / 2.0;
    let t_y0 = y_lo + ((y_hi - y_lo) - (rows - 1) as f64 * cell) / 2.0;
    let mut heights = Vec::with_capacity(cols * rows);
    let mut knots: Vec<usize> = (0..cols).step_by(KNOT_STEP).chain([cols - 1]).collect();
    knots.dedup();
    let mut at_knots = Vec::with_capacity(knots.len());
    for r in 0..rows {
        let y = t_y0 + r as f64 * cell;
        at_knots.clear();
        for &c in &knots {
            at_knots.push(mapping.inverse(x0 + c as f64 * cell, y)?);
        }
        for (k, pair) in knots.windows(2).enumerate() {
            let (c0, c1) = (pair[0], pair[1]);
            let ((ax, ay), (bx, by)) = (at_knots[k], at_knots[k + 1]);
            // The last window ends on the last column; others leave it to the next.
            let end = if c1 == cols - 1 { c1 + 1 } else { c1 };
            for c in c0..end {
                let t = (c - c0) as f64 / (c1 - c0) as f64;
                let (sx, sy) = (ax + t * (bx - ax), ay + t * (by - ay));
                heights.push(grid.height_at(sx, y0 + (sy - y0) / stretch) as f32);
            }
        }
    }
    let terrain = Terrain::new(grid.name(), cols, rows, cell, (x0, t_y0), heights)?
        .with_filled_cells(grid.filled_cells());
    Ok(Resampled {
        terrain,
        crs,
        proj,
        grown_from,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones() {
        assert_eq!(utm_zone_of(105.6, -10.5), (48, true));
        assert_eq!(utm_zone_of(-84.2, 36.3), (16, false));
        assert_eq!(utm_zone_of(-180.0, 0.0), (1, false));
        assert_eq!(utm_zone_of(180.0, 0.0), (60, false));
        assert_eq!(utm_zone_of(6.0, 45.0), (32, false));
        // Far outside ±180° (a wild projection's inverse): clamped, no overflow.
        assert_eq!(utm_zone_of(1.0e300, 10.0), (60, false));
        assert_eq!(utm_zone_of(-1.0e300, -10.0), (1, true));
        assert_eq!(utm_zone_of(f64::NAN, 0.0), (1, false));
    }

    const WGS84: &str = "+proj=longlat +datum=WGS84 +no_defs";

    fn degrees(grid: &Terrain, row_spacing: Option<f64>) -> Source<'_> {
        Source {
            grid,
            proj: Some(WGS84),
            row_spacing,
        }
    }

    #[test]
    fn a_plane_in_degrees_stays_a_plane_in_metres() {
        // 0.1° x 0.1° at 45°N, heights rising 100 m per 0.01° of latitude.
        let n = 101;
        let cell = 0.001;
        let heights: Vec<f32> = (0..n * n)
            .map(|i| ((i / n) as f64 * cell * 10_000.0) as f32)
            .collect();
        let grid = Terrain::new("t", n, n, cell, (6.0, 45.0), heights).unwrap();
        let r = resample(&degrees(&grid, None), Target::Utm, 1_000_000).unwrap();
        assert_eq!(r.crs.as_ref().and_then(|c| c.epsg), Some(32632));
        assert_eq!(r.grown_from, None);
        // East-west is the finer axis at 45°: 0.001° ≈ 78.8 m.
        let c = r.terrain.cell_size();
        assert!((c - 78.8).abs() < 0.5, "{c}");
        // The height at a UTM point equals the source plane at its latitude.
        let p = Projector::new(r.proj.as_deref().unwrap()).unwrap();
        let e = r.terrain.extent();
        let (x, y) = ((e.x_min + e.x_max) / 2.0, (e.y_min + e.y_max) / 2.0);
        let (_, lat) = p.to_wgs84(x, y).unwrap();
        let want = (lat - 45.0) * 10_000.0;
        assert!((r.terrain.height_at(x, y) - want).abs() < 0.5);
        // Over a limit the cell grows to fit (78.8 m → about 100 m for 1/1.6
        // of the cells), up to the coarser 111 m; beyond, refused.
        let all = r.terrain.cols() * r.terrain.rows();
        let fit = resample(&degrees(&grid, None), Target::Utm, all * 10 / 16).unwrap();
        assert!(fit.terrain.cols() * fit.terrain.rows() <= all * 10 / 16);
        assert!(fit.grown_from.is_some_and(|f| (f - c).abs() < 1e-9));
        let grown = fit.terrain.cell_size();
        assert!((grown / c - 1.6f64.sqrt()).abs() < 0.02, "{grown}");
        assert!(matches!(
            resample(&degrees(&grid, None), Target::Utm, 1000),
            Err(TerrainError::TooManyCells { limit: 1000, .. })
        ));
    }

    #[test]
    fn non_square_pixels_become_square_cells() {
        // 0.00275° x 0.00211° pixels at 47°N, heights = 10 000 × (lat − 47):
        // stored with rows 0.00275 apart, truly 0.00211 apart.
        let (cols, rows) = (60, 80);
        let (dx, dy) = (0.00275, 0.00211);
        let heights: Vec<f32> = (0..cols * rows)
            .map(|i| ((i / cols) as f64 * dy * 10_000.0) as f32)
            .collect();
        let grid = Terrain::new("t", cols, rows, dx, (8.0, 47.0), heights).unwrap();
        let r = resample(&degrees(&grid, Some(dy)), Target::Utm, 1_000_000).unwrap();
        // East-west: 0.00275° × 111.3 km × cos 47.08° ≈ 208.8 m; north-south
        // 0.00211° ≈ 234.6 m: the finer is east-west.
        let c = r.terrain.cell_size();
        assert!((c - 208.8).abs() < 1.0, "{c}");
        let p = Projector::new(r.proj.as_deref().unwrap()).unwrap();
        let e = r.terrain.extent();
        for (fx, fy) in [(0.5, 0.5), (0.1, 0.9), (0.9, 0.1)] {
            let (x, y) = (e.x_min + fx * e.width(), e.y_min + fy * e.height());
            let (_, lat) = p.to_wgs84(x, y).unwrap();
            let want = (lat - 47.0) * 10_000.0;
            assert!((r.terrain.height_at(x, y) - want).abs() < 0.5, "{fx},{fy}");
        }
        // The same in a local metric frame: 10 x 20 m pixels → 10 m cells.
        let heights: Vec<f32> = (0..cols * rows).map(|i| (i / cols) as f32).collect();
        let grid = Terrain::new("t", cols, rows, 10.0, (0.0, 0.0), heights).unwrap();
        let source = Source {
            grid: &grid,
            proj: None,
            row_spacing: Some(20.0),
        };
        let r = resample(&source, Target::Same, 1_000_000).unwrap();
        assert_eq!(r.terrain.cell_size(), 10.0);
        // Rows 20 m apart: 79 × 20 = 1580 m tall, 159 rows of 10 m.
        assert_eq!((r.terrain.cols(), r.terrain.rows()), (60, 159));
        // Height = file row = y / 20.
        assert!((r.terrain.height_at(5.0, 1000.0) - 50.0).abs() < 1e-4);
    }
}
