//! The raster-to-model transform from the geo-referencing tags.

use super::{invalid, unsupported};
use crate::terrain::error::TerrainError;

/// Raster coordinates (I, J) to model coordinates: `x = a·I + c`,
/// `y = e·J + f` (no rotation).
#[derive(Clone, Copy, Debug)]
pub(super) struct Affine {
    pub(super) a: f64,
    pub(super) c: f64,
    pub(super) e: f64,
    pub(super) f: f64,
}

pub(super) fn affine(
    scale: Option<Vec<f64>>,
    tiepoints: Option<Vec<f64>>,
    transform: Option<Vec<f64>>,
) -> Result<Affine, TerrainError> {
    let t = match (scale, tiepoints, transform) {
        (Some(s), Some(tp), _) => {
            if s.len() < 2 {
                return Err(invalid(format!("ModelPixelScaleTag has {} values, needs 3", s.len())));
            }
            if tp.len() < 6 || tp.len() % 6 != 0 {
                return Err(invalid(format!(
                    "ModelTiepointTag has {} values, needs a multiple of 6",
                    tp.len()
                )));
            }
            if tp.len() > 6 {
                return Err(unsupported(format!(
                    "{} tie points (ground control points); only one tie point with a pixel scale is supported",
                    tp.len() / 6
                )));
            }
            let (sx, sy) = (s[0], s[1]);
            let (i, j, x, y) = (tp[0], tp[1], tp[3], tp[4]);
            Affine {
                a: sx,
                c: x - i * sx,
                e: -sy,
                f: y + j * sy,
            }
        }
        (_, _, Some(m)) => {
            if m.len() != 16 {
                return Err(invalid(format!(
                    "ModelTransformationTag has {} values, needs 16",
                    m.len()
                )));
            }
            let size = m[0].abs().max(m[5].abs());
            if !(m[1].abs() <= 1e-12 * size && m[4].abs() <= 1e-12 * size) {
                return Err(unsupported(format!(
                    "ModelTransformationTag rotates or shears the grid (terms {} and {}); only north-up grids are supported",
                    m[1], m[4]
                )));
            }
            Affine {
                a: m[0],
                c: m[3],
                e: m[5],
                f: m[7],
            }
        }
        _ => {
            return Err(unsupported(
                "the TIFF has no geo-referencing: neither ModelPixelScaleTag with ModelTiepointTag nor ModelTransformationTag",
            ))
        }
    };
    if ![t.a, t.c, t.e, t.f].iter().all(|v| v.is_finite()) || t.a == 0.0 || t.e == 0.0 {
        return Err(invalid(format!(
            "degenerate geo-referencing: pixel size ({}, {}), offset ({}, {})",
            t.a, -t.e, t.c, t.f
        )));
    }
    Ok(t)
}
