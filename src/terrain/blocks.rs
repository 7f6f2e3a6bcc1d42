//! Height ranges of square blocks of cells: a coarse bound that lets path
//! checks skip stretches of a segment that are far above the ground.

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
        Self {
            cols: bcols,
            rows: brows,
            ranges,
        }
    }

    /// Bytes of its table on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.ranges.capacity() * std::mem::size_of::<(f32, f32)>()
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
}
