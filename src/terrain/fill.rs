//! Filling NODATA cells from their neighbours, shared by the DEM readers.
//!
//! The rule: NODATA cells are never read as ground. They are filled in
//! repeated passes; in each pass every NODATA cell with at least one valid
//! 8-neighbour gets the mean of its valid 8-neighbours, computed from the
//! state at the START of the pass (so the result does not depend on scan
//! order), until none remain. Each pass only visits the cells next to the
//! previous pass's fills, so the total work is O(cells).

use super::error::TerrainError;

/// The 8-neighbourhood in a fixed order (so sums are bit-reproducible).
const NEIGHBOURS: [(isize, isize); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

/// Calls `f` with the index of every in-grid 8-neighbour of `idx`.
#[inline]
fn for_each_neighbour(cols: usize, rows: usize, idx: usize, mut f: impl FnMut(usize)) {
    let (c, r) = ((idx % cols) as isize, (idx / cols) as isize);
    for (dc, dr) in NEIGHBOURS {
        let (nc, nr) = (c + dc, r + dr);
        if nc >= 0 && nr >= 0 && (nc as usize) < cols && (nr as usize) < rows {
            f(nr as usize * cols + nc as usize);
        }
    }
}

/// Fills the NaN cells of a `cols × rows` row-major grid by the rule in the
/// module doc and returns how many were filled.
///
/// Fails with [`TerrainError::NoValidCells`] when every cell is NaN, and with
/// [`TerrainError::InvalidGrid`] when `heights.len() != cols * rows`.
pub fn fill_nodata(cols: usize, rows: usize, heights: &mut [f32]) -> Result<usize, TerrainError> {
    let n = cols.saturating_mul(rows);
    if heights.len() != n {
        return Err(TerrainError::InvalidGrid(format!(
            "{cols} x {rows} grid needs {n} heights, got {}",
            heights.len()
        )));
    }
    let missing = heights.iter().filter(|h| h.is_nan()).count();
    if missing == 0 {
        return Ok(0);
    }
    if missing == n {
        return Err(TerrainError::NoValidCells { cells: n });
    }
    let mut queued = vec![false; n];
    let mut frontier: Vec<usize> = Vec::new();
    for idx in 0..n {
        if heights[idx].is_nan() {
            let mut has_valid = false;
            for_each_neighbour(cols, rows, idx, |nb| has_valid |= !heights[nb].is_nan());
            if has_valid {
                queued[idx] = true;
                frontier.push(idx);
            }
        }
    }
    let mut values: Vec<f32> = Vec::with_capacity(frontier.len());
    let mut next: Vec<usize> = Vec::new();
    let mut filled = 0usize;
    while !frontier.is_empty() {
        // Means from the state at the start of the pass...
        values.clear();
        for &idx in &frontier {
            let (mut sum, mut count) = (0.0f64, 0u32);
            for_each_neighbour(cols, rows, idx, |nb| {
                let h = heights[nb];
                if !h.is_nan() {
                    sum += f64::from(h);
                    count += 1;
                }
            });
            // count >= 1: the cell was queued next to a valid cell.
            values.push((sum / f64::from(count.max(1))) as f32);
        }
        // ...applied all at once.
        for (&idx, &v) in frontier.iter().zip(&values) {
            heights[idx] = v;
        }
        filled += frontier.len();
        next.clear();
        for &idx in &frontier {
            for_each_neighbour(cols, rows, idx, |nb| {
                if !queued[nb] && heights[nb].is_nan() {
                    queued[nb] = true;
                    next.push(nb);
                }
            });
        }
        std::mem::swap(&mut frontier, &mut next);
    }
    if filled != missing || heights.iter().any(|h| !h.is_finite()) {
        return Err(TerrainError::InvalidGrid(
            "NODATA filling left cells without a height".to_string(),
        ));
    }
    Ok(filled)
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: f32 = f32::NAN;

    #[test]
    fn fills_by_passes_of_neighbour_means() {
        // 4 x 3, valid cells only in the first column.
        let mut h = vec![
            10.0, N, N, N, //
            20.0, N, N, N, //
            30.0, N, N, N,
        ];
        assert_eq!(fill_nodata(4, 3, &mut h).unwrap(), 9);
        // Pass 1: column 1 from column 0 only (start-of-pass state).
        assert_eq!(h[1], 15.0); // (10 + 20) / 2
        assert_eq!(h[5], 20.0); // (10 + 20 + 30) / 3
        assert_eq!(h[9], 25.0);
        // Pass 2: column 2 from column 1.
        assert_eq!(h[2], 17.5); // (15 + 20) / 2
        assert_eq!(h[6], 20.0); // (15 + 20 + 25) / 3
        assert_eq!(h[3], 18.75); // (17.5 + 20) / 2
    }

    #[test]
    fn result_does_not_depend_on_orientation() {
        // Mirror the grid; the fill must mirror (up to summation order).
        let src = [1.0, N, 5.0, N, N, N, 9.0, N, 3.0, N, N, 7.0];
        let mut a = src.to_vec();
        let mut b: Vec<f32> = src.chunks(4).rev().flatten().copied().collect();
        fill_nodata(4, 3, &mut a).unwrap();
        fill_nodata(4, 3, &mut b).unwrap();
        let b: Vec<f32> = b.chunks(4).rev().flatten().copied().collect();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }

    #[test]
    fn errors() {
        let mut h = vec![N; 6];
        assert!(matches!(
            fill_nodata(3, 2, &mut h),
            Err(TerrainError::NoValidCells { cells: 6 })
        ));
        assert!(fill_nodata(3, 3, &mut h).is_err());
        let mut ok = vec![1.0; 6];
        assert_eq!(fill_nodata(3, 2, &mut ok).unwrap(), 0);
    }
}
