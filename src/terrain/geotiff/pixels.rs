//! Sample formats to heights: the NODATA rule, and reorientation.

use tiff::decoder::DecodingResult;

use super::{unsupported, NODATA_FLOOR};
use crate::terrain::error::TerrainError;

/// The NODATA rule of the module doc.
struct Nodata {
    value: Option<f64>,
    integer: bool,
}

impl Nodata {
    /// The height of a pixel value: NaN for NODATA, `None` when invalid.
    #[inline]
    fn height(&self, v: f64) -> Option<f32> {
        let is_nodata = v.is_nan()
            || match self.value {
                Some(nd) if self.integer => v == nd,
                Some(nd) => v == nd || (v as f32) == (nd as f32),
                None => false,
            }
            || (v.is_finite() && v <= NODATA_FLOOR);
        if is_nodata {
            Some(f32::NAN)
        } else if v.is_finite() && v.abs() <= f64::from(f32::MAX) {
            Some(v as f32)
        } else {
            None
        }
    }
}

/// A pixel no height can be (infinite, or beyond f32), as the file stores it.
pub(super) fn bad_pixel(index: usize, cols: usize, value: f64) -> TerrainError {
    TerrainError::HeightOutOfRange {
        cell: crate::terrain::error::Cell::File {
            row: index / cols + 1,
            column: index % cols + 1,
        },
        value,
    }
}

/// Heights (NaN = NODATA) in file order from the decoded samples.
pub(super) fn heights_of(
    data: DecodingResult,
    cols: usize,
    nodata: Option<f64>,
) -> Result<Vec<f32>, TerrainError> {
    fn convert<T: Copy>(
        v: &[T],
        cols: usize,
        rule: &Nodata,
        f: impl Fn(T) -> f64,
    ) -> Result<Vec<f32>, TerrainError> {
        v.iter()
            .enumerate()
            .map(|(i, &x)| {
                let x = f(x);
                rule.height(x).ok_or_else(|| bad_pixel(i, cols, x))
            })
            .collect()
    }
    let rule = &Nodata {
        value: nodata,
        integer: !matches!(
            data,
            DecodingResult::F16(_) | DecodingResult::F32(_) | DecodingResult::F64(_)
        ),
    };
    match data {
        DecodingResult::F32(mut v) => {
            // In place: no second buffer for the common case.
            for (i, x) in v.iter_mut().enumerate() {
                let d = f64::from(*x);
                *x = rule.height(d).ok_or_else(|| bad_pixel(i, cols, d))?;
            }
            Ok(v)
        }
        DecodingResult::F64(v) => convert(&v, cols, rule, |x| x),
        DecodingResult::F16(v) => convert(&v, cols, rule, |x| f64::from(x.to_f32())),
        DecodingResult::U8(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I8(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U16(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I16(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U32(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I32(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U64(_) | DecodingResult::I64(_) => {
            Err(unsupported("64-bit integer samples are not supported"))
        }
    }
}

/// Reverses the row order and/or the order within rows of a row-major grid.
pub(super) fn reorient(h: &mut [f32], cols: usize, rows: usize, flip_rows: bool, flip_cols: bool) {
    if flip_rows {
        for r in 0..rows / 2 {
            let (top, bottom) = h.split_at_mut((rows - 1 - r) * cols);
            top[r * cols..(r + 1) * cols].swap_with_slice(&mut bottom[..cols]);
        }
    }
    if flip_cols {
        for row in h.chunks_exact_mut(cols) {
            row.reverse();
        }
    }
}
