//! Height ranges of square blocks of cells: a coarse bound that lets path
//! checks skip stretches of a segment that are far above the ground, and a
//! pyramid of coarser ranges (2 × 2 blocks, 4 × 4, …) that bounds any
//! rectangle with at most four look-ups, so a whole segment high above the
//! ground is skipped at once.

/// Cells per block side.
pub const BLOCK_CELLS: usize = 8;

/// Min and max sample height of every block of `BLOCK_CELLS` × `BLOCK_CELLS`
/// cells (including the samples on the block's edges), so they bound the
/// bilinear surface anywhere inside the block.
#[derive(Clone, Debug)]
pub struct BlockRanges {
    cols: usize,
    rows: usize,
    ranges: Vec<(f32, f32)>,
    /// Level k + 1 merges 2 × 2 entries of level k; level 0 is `ranges`.
    pyramid: Vec<Level>,
}

#[derive(Clone, Debug)]
struct Level {
    cols: usize,
    rows: usize,
    ranges: Vec<(f32, f32)>,
}

impl Level {
    fn coarser(&self) -> Level {
        let (cols, rows) = (self.cols.div_ceil(2), self.rows.div_ceil(2));
        let mut ranges = vec![(f32::INFINITY, f32::NEG_INFINITY); cols * rows];
        for r in 0..self.rows {
            for c in 0..self.cols {
                let (lo, hi) = self.ranges[r * self.cols + c];
                let e = &mut ranges[(r / 2) * cols + c / 2];
                e.0 = e.0.min(lo);
                e.1 = e.1.max(hi);
            }
        }
        Level { cols, rows, ranges }
    }
}

impl BlockRanges {
    /// Builds the ranges of a `cols` × `rows` sample grid (row-major heights).
    pub fn new(cols: usize, rows: usize, heights: &[f32]) -> Self {
        let bcols = (cols - 1).div_ceil(BLOCK_CELLS).max(1);
        let brows = (rows - 1).div_ceil(BLOCK_CELLS).max(1);
        let mut ranges = vec![(f32::INFINITY, f32::NEG_INFINITY); bcols * brows];
        for r in 0..rows {
            // A sample on a block edge belongs to both neighbouring blocks.
            let br_lo = r.saturating_sub(1) / BLOCK_CELLS;
            let br_hi = (r / BLOCK_CELLS).min(brows - 1);
            for c in 0..cols {
                let h = heights[r * cols + c];
                let bc_lo = c.saturating_sub(1) / BLOCK_CELLS;
                let bc_hi = (c / BLOCK_CELLS).min(bcols - 1);
                for br in br_lo..=br_hi {
                    for bc in bc_lo..=bc_hi {
                        let e = &mut ranges[br * bcols + bc];
                        e.0 = e.0.min(h);
                        e.1 = e.1.max(h);
                    }
                }
            }
        }
        let mut pyramid = Vec::new();
        let mut level = Level {
            cols: bcols,
            rows: brows,
            ranges: ranges.clone(),
        };
        while level.cols > 1 || level.rows > 1 {
            level = level.coarser();
            pyramid.push(level.clone());
        }
        Self {
            cols: bcols,
            rows: brows,
            ranges,
            pyramid,
        }
    }

    /// Bytes of its tables on the heap.
    pub fn heap_bytes(&self) -> usize {
        let entries = self.ranges.capacity()
            + self
                .pyramid
                .iter()
                .map(|l| l.ranges.capacity())
                .sum::<usize>();
        entries * std::mem::size_of::<(f32, f32)>()
    }

    /// (min, max) over the blocks bc0..=bc1 × br0..=br1 (clamped to the
    /// grid, any order), from the coarsest pyramid level at which the span
    /// covers at most 2 × 2 entries: a bound, possibly loose, never tight
    /// by accident.
    pub fn range_over(&self, bc: (i64, i64), br: (i64, i64)) -> (f64, f64) {
        let clamp = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
        let (c0, c1) = (
            clamp(bc.0.min(bc.1), self.cols),
            clamp(bc.0.max(bc.1), self.cols),
        );
        let (r0, r1) = (
            clamp(br.0.min(br.1), self.rows),
            clamp(br.0.max(br.1), self.rows),
        );
        // With 2^shift > the span, the span covers at most two entries of
        // that level per axis (no search for the tightest level).
        let span = (c1 - c0).max(r1 - r0);
        let shift = ((usize::BITS - span.leading_zeros()) as usize).min(self.pyramid.len());
        let (cols, ranges) = if shift == 0 {
            (self.cols, &self.ranges)
        } else {
            let level = &self.pyramid[shift - 1];
            (level.cols, &level.ranges)
        };
        // The (at most) four entries, a repeated one when the span is narrower.
        let (cl, ch, rl, rh) = (c0 >> shift, c1 >> shift, r0 >> shift, r1 >> shift);
        let at = |r: usize, c: usize| ranges[r * cols + c];
        let (a, b, c, d) = (at(rl, cl), at(rl, ch), at(rh, cl), at(rh, ch));
        let lo = a.0.min(b.0).min(c.0.min(d.0));
        let hi = a.1.max(b.1).max(c.1.max(d.1));
        (f64::from(lo), f64::from(hi))
    }

    /// (min, max) of block (bc, br), clamped to the grid.
    pub fn range(&self, bc: i64, br: i64) -> (f64, f64) {
        let bc = bc.clamp(0, self.cols as i64 - 1) as usize;
        let br = br.clamp(0, self.rows as i64 - 1) as usize;
        let (lo, hi) = self.ranges[br * self.cols + bc];
        (f64::from(lo), f64::from(hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_bound_their_cells_including_shared_edges() {
        // 18 × 10 samples: 17 × 9 cells → 3 × 2 blocks.
        let (cols, rows) = (18, 10);
        let heights: Vec<f32> = (0..cols * rows).map(|i| (i % cols) as f32).collect();
        let b = BlockRanges::new(cols, rows, &heights);
        assert_eq!((b.cols, b.rows), (3, 2));
        // Block 0 spans columns 0..=8, block 1 spans 8..=16, block 2 16..=17.
        assert_eq!(b.range(0, 0), (0.0, 8.0));
        assert_eq!(b.range(1, 1), (8.0, 16.0));
        assert_eq!(b.range(2, 0), (16.0, 17.0));
        assert_eq!(b.range(9, -3), (16.0, 17.0));
    }

    #[test]
    fn the_pyramid_bounds_every_rectangle_of_blocks() {
        use rand::{Rng, SeedableRng};
        let (cols, rows) = (203, 117);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let heights: Vec<f32> = (0..cols * rows)
            .map(|_| rng.random_range(-50.0..900.0))
            .collect();
        let b = BlockRanges::new(cols, rows, &heights);
        for _ in 0..2000 {
            let (c0, c1) = (
                rng.random_range(0..b.cols as i64),
                rng.random_range(0..b.cols as i64),
            );
            let (r0, r1) = (
                rng.random_range(0..b.rows as i64),
                rng.random_range(0..b.rows as i64),
            );
            let (lo, hi) = b.range_over((c0, c1), (r0, r1));
            for r in r0.min(r1)..=r0.max(r1) {
                for c in c0.min(c1)..=c0.max(c1) {
                    let (l, h) = b.range(c, r);
                    assert!(lo <= l && h <= hi, "({c}, {r}) outside the bound");
                }
            }
        }
        // One block: exactly its range.
        assert_eq!(b.range_over((3, 3), (2, 2)), b.range(3, 2));
    }
}
