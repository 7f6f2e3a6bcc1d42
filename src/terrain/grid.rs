//! The terrain grid: a regular, node-registered grid of f32 heights with
//! bilinear sampling and precomputed statistics.

use serde::{Deserialize, Serialize};

use super::blocks::{BlockRanges, BLOCK_CELLS};
use super::error::TerrainError;

/// Hard upper bound on the number of samples of any [`Terrain`], whatever the
/// configured limits say (100 million f32 = 400 MB).
pub const MAX_CELLS_HARD: usize = 100_000_000;

/// Rectangle spanned by the first and last sample coordinates of a grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Extent {
    /// x of column 0.
    pub x_min: f64,
    /// x of the last column.
    pub x_max: f64,
    /// y of row 0 (the southernmost row).
    pub y_min: f64,
    /// y of the last (northernmost) row.
    pub y_max: f64,
}

impl Extent {
    /// `x_max - x_min`.
    pub fn width(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// `y_max - y_min`.
    pub fn height(&self) -> f64 {
        self.y_max - self.y_min
    }

    /// Whether (x, y) lies inside the extent, edges included. NaN is outside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x_min && x <= self.x_max && y >= self.y_min && y <= self.y_max
    }
}

/// Height statistics over all samples, computed once at construction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct HeightStats {
    /// Lowest sample.
    pub min: f64,
    /// Highest sample.
    pub max: f64,
    /// Arithmetic mean of all samples.
    pub mean: f64,
}

/// Metadata of a terrain, without the heights (what an API lists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct TerrainInfo {
    /// Name of the terrain.
    pub name: String,
    /// Samples per row.
    pub cols: usize,
    /// Number of rows.
    pub rows: usize,
    /// Distance between neighbouring samples (m, or the file's unit).
    pub cell_size: f64,
    /// Coordinates of sample (0, 0).
    #[schema(schema_with = origin_schema)]
    pub origin: (f64, f64),
    /// First/last sample coordinates.
    pub extent: Extent,
    /// Height statistics.
    pub stats: HeightStats,
    /// NODATA cells that were filled from their neighbours.
    pub filled_cells: usize,
}

/// `origin`: serde writes the tuple as `[x, y]`; the derived schema's
/// `prefixItems` with `items: false` stops openapi-python-client, so it is
/// stated as an array of exactly two numbers.
fn origin_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, KnownFormat, ObjectBuilder, SchemaFormat, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double))),
        )
        .min_items(Some(2))
        .max_items(Some(2))
        .description(Some("Coordinates [x, y] of sample (0, 0)."))
        .build()
}

/// A regular, node-registered grid of heights.
///
/// `cols × rows` samples, square cells of `cell_size`; sample `(col, row)` is
/// at `x = origin_x + col * cell_size`, `y = origin_y + row * cell_size`.
/// Row 0 is the SOUTHERNMOST row (y grows with the row index). Heights are
/// stored row-major from row 0. Every height is finite.
#[derive(Clone, Debug)]
pub struct Terrain {
    name: String,
    cols: usize,
    rows: usize,
    cell_size: f64,
    inv_cell: f64,
    origin_x: f64,
    origin_y: f64,
    /// `(cols - 1) as f64`, the largest fractional column.
    max_fx: f64,
    /// `(rows - 1) as f64`, the largest fractional row.
    max_fy: f64,
    heights: Vec<f32>,
    extent: Extent,
    stats: HeightStats,
    filled_cells: usize,
    blocks: BlockRanges,
}

impl Terrain {
    /// Builds a terrain from row-major heights (row 0 = south first).
    ///
    /// Fails unless `cols, rows >= 2`, `cols * rows <= MAX_CELLS_HARD`,
    /// `heights.len() == cols * rows`, and the cell size, origin, extent and
    /// every height are within [`super::bounds`] (which names the offending
    /// field or cell).
    pub fn new(
        name: impl Into<String>,
        cols: usize,
        rows: usize,
        cell_size: f64,
        origin: (f64, f64),
        heights: Vec<f32>,
    ) -> Result<Terrain, TerrainError> {
        // Named fields, so a JSON grid's problem has a pointer.
        for (field, n) in [("cols", cols), ("rows", rows)] {
            if n < 2 {
                return Err(TerrainError::Field {
                    field,
                    message: format!("must be at least 2 (a grid needs 2 x 2 samples), got {n}"),
                });
            }
        }
        let cells = (cols as u128) * (rows as u128);
        if cells > MAX_CELLS_HARD as u128 {
            return Err(TerrainError::TooManyCells {
                cells,
                limit: MAX_CELLS_HARD,
            });
        }
        super::bounds::geometry(cols, rows, cell_size, origin)?;
        let expected = cols * rows;
        if heights.len() != expected {
            return Err(TerrainError::Field {
                field: "heights",
                message: format!(
                    "a {cols} x {rows} grid needs {expected} heights, got {}",
                    heights.len()
                ),
            });
        }
        let max_fx = (cols - 1) as f64;
        let max_fy = (rows - 1) as f64;
        let extent = Extent {
            x_min: origin.0,
            x_max: origin.0 + max_fx * cell_size,
            y_min: origin.1,
            y_max: origin.1 + max_fy * cell_size,
        };
        super::bounds::heights(&heights, cols)?;
        let mut min = f32::INFINITY;
        let mut max = f32::NEG_INFINITY;
        let mut sum = 0.0f64;
        for &h in &heights {
            min = min.min(h);
            max = max.max(h);
            sum += f64::from(h);
        }
        let stats = HeightStats {
            min: f64::from(min),
            max: f64::from(max),
            mean: sum / expected as f64,
        };
        let blocks = BlockRanges::new(cols, rows, &heights);
        Ok(Terrain {
            blocks,
            name: name.into(),
            cols,
            rows,
            cell_size,
            inv_cell: 1.0 / cell_size,
            origin_x: origin.0,
            origin_y: origin.1,
            max_fx,
            max_fy,
            heights,
            extent,
            stats,
            filled_cells: 0,
        })
    }

    /// Height of the sample nearest to (x, y), rounding half away from zero
    /// as MATLAB's `round` does (for the SPSO benchmark's `H(round(y),
    /// round(x))`); clamped to the grid like [`Terrain::height_at`].
    pub fn height_nearest(&self, x: f64, y: f64) -> f64 {
        let (fx, fy) = self.frac(x, y);
        f64::from(self.height(fx.round() as usize, fy.round() as usize))
    }

    /// Side of a block of [`BLOCK_CELLS`] cells (m).
    pub fn block_size(&self) -> f64 {
        self.cell_size * BLOCK_CELLS as f64
    }

    /// (min, max) ground height anywhere in the block containing (x, y):
    /// a bound on [`Terrain::height_at`] over that block.
    pub fn block_range_at(&self, x: f64, y: f64) -> (f64, f64) {
        let (fx, fy) = self.frac(x, y);
        let per = BLOCK_CELLS as f64;
        self.blocks.range((fx / per) as i64, (fy / per) as i64)
    }

    /// Bytes it holds on the heap: the heights and the block ranges.
    pub fn heap_bytes(&self) -> usize {
        self.heights.capacity() * std::mem::size_of::<f32>() + self.blocks.heap_bytes()
    }

    /// (min, max) ground height anywhere in the rectangle spanned by
    /// (x0, y0) and (x1, y1) (corners in any order, clamped to the grid):
    /// a bound on [`Terrain::height_at`] there, from the block pyramid.
    pub fn range_in_rect(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> (f64, f64) {
        let (ax, ay) = self.frac(x0, y0);
        let (bx, by) = self.frac(x1, y1);
        let per = BLOCK_CELLS as f64;
        self.blocks.range_over(
            ((ax / per) as i64, (bx / per) as i64),
            ((ay / per) as i64, (by / per) as i64),
        )
    }

    /// Records how many NODATA cells were filled (used by the readers).
    pub fn with_filled_cells(mut self, filled_cells: usize) -> Self {
        self.filled_cells = filled_cells;
        self
    }

    /// The smallest sub-grid whose samples cover `[x0, x1] × [y0, y1]`
    /// (grid coordinates) clipped to the grid: a `bbox` crop. Fails (field
    /// `bbox`) when the box is empty, misses the grid or covers fewer than
    /// 2 × 2 samples.
    pub fn crop(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> Result<Terrain, TerrainError> {
        let field = |message: String| TerrainError::Field {
            field: "bbox",
            message,
        };
        // Written so that NaN fails.
        if !(x0 < x1 && y0 < y1) {
            return Err(field(format!(
                "must be west,south,east,north with west < east and south < north, got {x0},{y0},{x1},{y1}"
            )));
        }
        let e = self.extent;
        if x1 < e.x_min || x0 > e.x_max || y1 < e.y_min || y0 > e.y_max {
            return Err(field(format!(
                "({x0}, {y0})–({x1}, {y1}) does not overlap the grid (x {}..{}, y {}..{})",
                e.x_min, e.x_max, e.y_min, e.y_max
            )));
        }
        let index = |v: f64, o: f64, last: usize, up: bool| {
            let f = (v - o) * self.inv_cell;
            let f = if up { f.ceil() } else { f.floor() };
            f.clamp(0.0, last as f64) as usize
        };
        let (c0, c1) = (
            index(x0, e.x_min, self.cols - 1, false),
            index(x1, e.x_min, self.cols - 1, true),
        );
        let (r0, r1) = (
            index(y0, e.y_min, self.rows - 1, false),
            index(y1, e.y_min, self.rows - 1, true),
        );
        let (cols, rows) = (c1 - c0 + 1, r1 - r0 + 1);
        if cols < 2 || rows < 2 {
            return Err(field(format!(
                "covers {cols} x {rows} samples of the grid; it needs at least 2 x 2"
            )));
        }
        let mut heights = Vec::with_capacity(cols * rows);
        for r in r0..=r1 {
            heights.extend_from_slice(&self.heights[r * self.cols + c0..=r * self.cols + c1]);
        }
        let origin = (
            self.origin_x + c0 as f64 * self.cell_size,
            self.origin_y + r0 as f64 * self.cell_size,
        );
        Ok(Terrain::new(
            self.name.clone(),
            cols,
            rows,
            self.cell_size,
            origin,
            heights,
        )?
        .with_filled_cells(self.filled_cells))
    }

    /// Same terrain under another name.
    pub fn rename(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// Name of the terrain (file name, preset name, ...).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Samples per row.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Distance between neighbouring samples.
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Coordinates of sample (0, 0), the south-west sample.
    pub fn origin(&self) -> (f64, f64) {
        (self.origin_x, self.origin_y)
    }

    /// First/last sample coordinates.
    pub fn extent(&self) -> Extent {
        self.extent
    }

    /// Height statistics (computed once at construction).
    pub fn stats(&self) -> HeightStats {
        self.stats
    }

    /// NODATA cells that were filled from their neighbours (0 when the source
    /// had none or is synthetic).
    pub fn filled_cells(&self) -> usize {
        self.filled_cells
    }

    /// All heights, row-major from row 0 (south).
    pub fn heights(&self) -> &[f32] {
        &self.heights
    }

    /// Metadata without the heights.
    pub fn info(&self) -> TerrainInfo {
        TerrainInfo {
            name: self.name.clone(),
            cols: self.cols,
            rows: self.rows,
            cell_size: self.cell_size,
            origin: self.origin(),
            extent: self.extent,
            stats: self.stats,
            filled_cells: self.filled_cells,
        }
    }

    /// x coordinate of column `col` (not clamped).
    pub fn x_of(&self, col: usize) -> f64 {
        self.origin_x + col as f64 * self.cell_size
    }

    /// y coordinate of row `row` (not clamped).
    pub fn y_of(&self, row: usize) -> f64 {
        self.origin_y + row as f64 * self.cell_size
    }

    /// Sample at (col, row). Indices past the grid are clamped to the last
    /// column/row (so this never panics); use [`Terrain::get`] to detect them.
    #[inline]
    pub fn height(&self, col: usize, row: usize) -> f32 {
        let col = col.min(self.cols - 1);
        let row = row.min(self.rows - 1);
        self.heights[row * self.cols + col]
    }

    /// Sample at (col, row), or `None` outside the grid.
    pub fn get(&self, col: usize, row: usize) -> Option<f32> {
        if col < self.cols && row < self.rows {
            Some(self.heights[row * self.cols + col])
        } else {
            None
        }
    }

    /// Fractional column/row of a point, clamped to the grid. NaN maps to 0
    /// (`f64::max` returns the non-NaN operand), infinities to the edges.
    #[inline(always)]
    fn frac(&self, x: f64, y: f64) -> (f64, f64) {
        let fx = ((x - self.origin_x) * self.inv_cell)
            .max(0.0)
            .min(self.max_fx);
        let fy = ((y - self.origin_y) * self.inv_cell)
            .max(0.0)
            .min(self.max_fy);
        (fx, fy)
    }

    /// Ground height at (x, y) by bilinear interpolation between the four
    /// surrounding samples.
    ///
    /// Points outside the extent are CLAMPED to the nearest edge (the height
    /// of the closest point of the extent is returned); callers that care
    /// must check [`Extent::contains`] themselves. A NaN coordinate is
    /// treated as the low edge of its axis. The result is always finite and
    /// within `[stats().min, stats().max]`. O(1), no allocation.
    #[inline]
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let (fx, fy) = self.frac(x, y);
        // fx in [0, cols-1]; the cell index is at most cols-2 so that the
        // right/top neighbours exist (tx = 1 on the last column). Indices go
        // through i64, which converts faster than usize and is exact here.
        // fx >= 0, so truncation is floor.
        let i = (fx as i64).min(self.cols as i64 - 2);
        let j = (fy as i64).min(self.rows as i64 - 2);
        let tx = fx - i as f64;
        let ty = fy - j as f64;
        let cols = self.cols;
        let base = j as usize * cols + i as usize;
        // One bounds check for the whole 2 x 2 neighbourhood.
        let s = &self.heights[base..base + cols + 2];
        let h00 = f64::from(s[0]);
        let h10 = f64::from(s[1]);
        let h01 = f64::from(s[cols]);
        let h11 = f64::from(s[cols + 1]);
        let south = h00 + (h10 - h00) * tx;
        let north = h01 + (h11 - h01) * tx;
        south + (north - south) * ty
    }

    /// Highest sample of the cells touched by the rectangle spanned by
    /// (x0, y0) and (x1, y1) (corners in any order), clamped to the grid.
    ///
    /// Every sample of every cell that intersects the rectangle is included,
    /// so the result bounds [`Terrain::height_at`] from above anywhere in the
    /// rectangle. Cost is proportional to the number of samples covered.
    pub fn max_height_in_rect(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> f64 {
        let (ax, ay) = self.frac(x0, y0);
        let (bx, by) = self.frac(x1, y1);
        let c0 = ax.min(bx).floor() as usize;
        let c1 = (ax.max(bx).ceil() as usize).min(self.cols - 1);
        let r0 = ay.min(by).floor() as usize;
        let r1 = (ay.max(by).ceil() as usize).min(self.rows - 1);
        let mut max = f32::NEG_INFINITY;
        for row in r0..=r1 {
            let start = row * self.cols;
            for &h in &self.heights[start + c0..=start + c1] {
                max = max.max(h);
            }
        }
        f64::from(max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// z = a + b x + c y on a grid whose sample values are exact in f32
    /// (dyadic coefficients, cell size and origin), so the only error left
    /// is the f64 interpolation itself.
    fn plane_grid(origin: (f64, f64)) -> (Terrain, [f64; 3]) {
        let (cols, rows, cs) = (37, 23, 2.5);
        let coef = [120.5, 0.25, -0.375];
        let mut h = Vec::with_capacity(cols * rows);
        for r in 0..rows {
            for c in 0..cols {
                let x = origin.0 + c as f64 * cs;
                let y = origin.1 + r as f64 * cs;
                let z = coef[0] + coef[1] * x + coef[2] * y;
                assert_eq!(f64::from(z as f32), z, "test plane must be f32-exact");
                h.push(z as f32);
            }
        }
        (Terrain::new("p", cols, rows, cs, origin, h).unwrap(), coef)
    }

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1.0)
    }

    #[test]
    fn bilinear_is_exact_on_planes() {
        for origin in [(0.0, 0.0), (1024.0, -512.0), (-3000.5, 777.25)] {
            let (t, [a, b, c]) = plane_grid(origin);
            let e = t.extent();
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            for _ in 0..10_000 {
                let x = e.x_min + rng.random::<f64>() * e.width();
                let y = e.y_min + rng.random::<f64>() * e.height();
                let want = a + b * x + c * y;
                let got = t.height_at(x, y);
                assert!(rel_err(got, want) < 1e-9, "({x}, {y}): {got} vs {want}");
            }
            // Exact at every sample, including the last row/column.
            for r in 0..t.rows() {
                for col in 0..t.cols() {
                    let got = t.height_at(t.x_of(col), t.y_of(r));
                    let want = f64::from(t.height(col, r));
                    assert!(rel_err(got, want) < 1e-12, "sample ({col}, {r})");
                }
            }
            // Corners of the extent.
            assert_eq!(t.height_at(e.x_min, e.y_min), f64::from(t.height(0, 0)));
            let top = f64::from(t.height(t.cols() - 1, t.rows() - 1));
            assert!(rel_err(t.height_at(e.x_max, e.y_max), top) < 1e-12);
        }
    }

    #[test]
    fn bilinear_mixes_the_four_neighbours() {
        // Non-planar cell: bilinear gives the mean at the centre.
        let t = Terrain::new("q", 2, 2, 10.0, (5.0, 5.0), vec![0.0, 10.0, 20.0, 50.0]).unwrap();
        assert_eq!(t.height_at(10.0, 10.0), 20.0);
        assert_eq!(t.height_at(15.0, 5.0), 10.0);
        assert_eq!(t.height_at(5.0, 15.0), 20.0);
        assert_eq!(t.height_at(15.0, 15.0), 50.0);
        assert_eq!(t.height_at(10.0, 5.0), 5.0);
        assert_eq!(t.height_at(10.0, 15.0), 35.0);
    }

    #[test]
    fn outside_points_are_clamped_to_the_edge() {
        let (t, [a, b, c]) = plane_grid((1024.0, -512.0));
        let e = t.extent();
        let plane = |x: f64, y: f64| a + b * x + c * y;
        let ym = 0.5 * (e.y_min + e.y_max);
        let xm = 0.5 * (e.x_min + e.x_max);
        assert!(rel_err(t.height_at(e.x_min - 500.0, ym), plane(e.x_min, ym)) < 1e-12);
        assert!(rel_err(t.height_at(e.x_max + 1.0, ym), plane(e.x_max, ym)) < 1e-12);
        assert!(rel_err(t.height_at(xm, e.y_min - 3.0), plane(xm, e.y_min)) < 1e-12);
        assert!(rel_err(t.height_at(xm, e.y_max + 1e9), plane(xm, e.y_max)) < 1e-12);
        assert!(
            rel_err(
                t.height_at(f64::INFINITY, f64::NEG_INFINITY),
                plane(e.x_max, e.y_min)
            ) < 1e-12
        );
        // NaN never panics and stays finite.
        let h = t.height_at(f64::NAN, f64::NAN);
        assert!(h.is_finite());
        assert_eq!(h, f64::from(t.height(0, 0)));
        assert!(!e.contains(f64::NAN, ym));
        assert!(e.contains(e.x_min, e.y_max));
        assert!(!e.contains(e.x_max + 1e-9, ym));
    }

    #[test]
    fn stats_extent_and_accessors() {
        let h: Vec<f32> = (0..12).map(|v| v as f32 * 2.0 - 5.0).collect(); // -5..17
        let t = Terrain::new("s", 4, 3, 5.0, (100.0, 200.0), h).unwrap();
        let s = t.stats();
        assert_eq!(s.min, -5.0);
        assert_eq!(s.max, 17.0);
        assert_eq!(s.mean, 6.0);
        let e = t.extent();
        assert_eq!(
            (e.x_min, e.x_max, e.y_min, e.y_max),
            (100.0, 115.0, 200.0, 210.0)
        );
        assert_eq!((e.width(), e.height()), (15.0, 10.0));
        assert_eq!(t.height(1, 2), 13.0);
        assert_eq!(t.height(99, 99), 17.0);
        assert_eq!(t.get(4, 0), None);
        assert_eq!(t.get(3, 0), Some(1.0));
        // row grows with y
        assert_eq!(t.height_at(100.0, 210.0), -5.0 + 2.0 * 8.0);
        let t = t.with_filled_cells(3).rename("x");
        assert_eq!((t.name(), t.filled_cells()), ("x", 3));
        assert_eq!(t.info().stats, s);
    }

    #[test]
    fn max_in_rect_bounds_height_at() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let h: Vec<f32> = (0..40 * 30).map(|_| rng.random_range(0.0..100.0)).collect();
        let t = Terrain::new("r", 40, 30, 10.0, (-50.0, 20.0), h).unwrap();
        for _ in 0..2000 {
            let x0 = rng.random_range(-100.0..400.0);
            let y0 = rng.random_range(0.0..330.0);
            let x1 = x0 + rng.random_range(-60.0..60.0);
            let y1 = y0 + rng.random_range(-60.0..60.0);
            let m = t.max_height_in_rect(x0, y0, x1, y1);
            for k in 0..=10 {
                let f = k as f64 / 10.0;
                let (x, y) = (x0 + (x1 - x0) * f, y0 + (y1 - y0) * f);
                assert!(t.height_at(x, y) <= m + 1e-9);
            }
        }
        // Whole grid and a single sample.
        assert_eq!(t.max_height_in_rect(-1e9, -1e9, 1e9, 1e9), t.stats().max);
        assert_eq!(
            t.max_height_in_rect(-50.0, 20.0, -50.0, 20.0),
            f64::from(t.height(0, 0))
        );
        assert!(t
            .max_height_in_rect(f64::NAN, 0.0, f64::NAN, 1.0)
            .is_finite());
    }

    #[test]
    fn invalid_grids_are_rejected() {
        let ok = |c: usize, r: usize| vec![0.0f32; c * r];
        assert!(Terrain::new("a", 1, 5, 1.0, (0.0, 0.0), ok(1, 5)).is_err());
        assert!(Terrain::new("a", 2, 2, 0.0, (0.0, 0.0), ok(2, 2)).is_err());
        assert!(Terrain::new("a", 2, 2, -1.0, (0.0, 0.0), ok(2, 2)).is_err());
        assert!(Terrain::new("a", 2, 2, f64::NAN, (0.0, 0.0), ok(2, 2)).is_err());
        assert!(Terrain::new("a", 2, 2, 1.0, (f64::INFINITY, 0.0), ok(2, 2)).is_err());
        assert!(Terrain::new("a", 2, 2, 1.0, (0.0, 0.0), ok(2, 3)).is_err());
        assert!(Terrain::new("a", 2, 2, 1.0, (0.0, 0.0), vec![0.0, f32::NAN, 0.0, 0.0]).is_err());
        assert!(Terrain::new("a", 2, 2, 1e308, (1e308, 0.0), ok(2, 2)).is_err());
        let e = Terrain::new("a", 20_000, 20_000, 1.0, (0.0, 0.0), Vec::new()).unwrap_err();
        assert!(matches!(e, TerrainError::TooManyCells { .. }), "{e}");
        assert!(e.to_string().contains("100000000"), "{e}");
        let e = Terrain::new("a", usize::MAX, usize::MAX, 1.0, (0.0, 0.0), Vec::new());
        assert!(e.is_err());
    }
}
