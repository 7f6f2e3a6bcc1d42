//! The built-in terrains (`builtin:NAME`): the synthetic `paper` terrain,
//! `spso-christmas`, the SPSO benchmark's DEM in the benchmark's frame, and
//! the real DEMs of the data directory in their own metric frames (the
//! real-terrain suite flies over them).

use super::error::TerrainError;
use super::geotiff::read_geotiff;
use super::grid::Terrain;
use super::synthetic::paper;
use super::ReadLimits;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Names accepted by [`builtin`].
pub const BUILTIN_NAMES: &[&str] = &[
    "paper",
    "spso-christmas",
    "jacksboro",
    "christmas",
    "olinda",
    "hugo",
];

/// The real DEMs of the data directory, by built-in name: file and format.
/// All four are metric (UTM, MGA or a local frame), so they are used in
/// their own coordinates, as the files give them.
const REAL_DEMS: [(&str, &str); 4] = [
    ("jacksboro", "jacksboro_fault_dem_utm16n_90m.asc"),
    ("christmas", "ChrismasTerrain.tif"),
    ("olinda", "olinda_dem_utm25s.tif"),
    ("hugo", "hugo_site.asc"),
];

/// Where the real DEMs live: `RIDGELINE_DATA_DIR`, else `../shared/data`
/// (relative to the working directory, i.e. a checkout's root).
pub fn data_dir() -> PathBuf {
    std::env::var_os("RIDGELINE_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared/data"))
}

/// A built-in terrain by name; `None` for an unknown name, or for
/// `spso-christmas` when its file is not in [`data_dir`].
pub fn builtin(name: &str) -> Option<Terrain> {
    match name {
        "paper" => Some(paper()),
        "spso-christmas" => spso_christmas().ok().cloned(),
        other => real_dem(other).ok().cloned(),
    }
}

/// A real DEM of the data directory by built-in name, read once.
pub fn real_dem(name: &str) -> Result<&'static Terrain, TerrainError> {
    static CACHE: [OnceLock<Result<Terrain, String>>; 4] = [
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
        OnceLock::new(),
    ];
    let Some(i) = REAL_DEMS.iter().position(|(n, _)| *n == name) else {
        return Err(TerrainError::InvalidGrid(format!(
            "no built-in terrain {name:?}"
        )));
    };
    CACHE[i]
        .get_or_init(|| {
            let path = data_dir().join(REAL_DEMS[i].1);
            let read = |e: std::io::Error| format!("{}: {e}", path.display());
            let limits = ReadLimits::default();
            let grid = if path.extension().is_some_and(|e| e == "asc") {
                let text = std::fs::read_to_string(&path).map_err(read)?;
                super::parse_asc(&text, name, &limits).map_err(|e| e.to_string())?
            } else {
                let bytes = std::fs::read(&path).map_err(read)?;
                read_geotiff(&bytes, name, &limits)
                    .map_err(|e| e.to_string())?
                    .0
            };
            Ok(grid.rename(name))
        })
        .as_ref()
        .map_err(|e| TerrainError::InvalidGrid(e.clone()))
}

/// `ChrismasTerrain.tif` in the SPSO benchmark's frame, read once.
pub fn spso_christmas() -> Result<&'static Terrain, &'static TerrainError> {
    static CACHE: OnceLock<Result<Terrain, TerrainError>> = OnceLock::new();
    CACHE
        .get_or_init(|| {
            let path = data_dir().join("ChrismasTerrain.tif");
            let bytes = std::fs::read(&path).map_err(|e| {
                TerrainError::Io(std::io::Error::new(
                    e.kind(),
                    format!("{}: {e}", path.display()),
                ))
            })?;
            let (grid, _) = read_geotiff(&bytes, "spso-christmas", &ReadLimits::default())?;
            benchmark_frame(&grid, "spso-christmas")
        })
        .as_ref()
}

/// The SPSO benchmark's frame for a north-up grid: grid indices (x = column,
/// y = image row counted from the NORTH edge, both from 1, one unit per
/// cell), heights below 0 set to 0, as `CreateModel.m` does. The benchmark's
/// `H(round(y), round(x))` is then [`Terrain::height_nearest`] at (x, y).
pub fn benchmark_frame(grid: &Terrain, name: &str) -> Result<Terrain, TerrainError> {
    let (cols, rows) = (grid.cols(), grid.rows());
    // Our row 0 is the south edge; the benchmark's row 1 is the north edge.
    let heights = (0..rows)
        .rev()
        .flat_map(|r| (0..cols).map(move |c| (c, r)))
        .map(|(c, r)| grid.height(c, r).max(0.0))
        .collect();
    Terrain::new(name, cols, rows, 1.0, (1.0, 1.0), heights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_have_their_names() {
        assert!(builtin("nope").is_none());
        assert_eq!(builtin("paper").unwrap().heights(), paper().heights());
        for name in BUILTIN_NAMES {
            assert_eq!(
                builtin(name).expect("data dir present in tests").name(),
                *name
            );
        }
    }

    #[test]
    fn benchmark_frame_flips_rows_and_clamps_negatives() {
        // 3 × 2 grid, row 0 (south) = [1, −2, 3], row 1 (north) = [4, 5, 6].
        let g = Terrain::new(
            "g",
            3,
            2,
            5.0,
            (100.0, 200.0),
            vec![1.0, -2.0, 3.0, 4.0, 5.0, 6.0],
        )
        .unwrap();
        let b = benchmark_frame(&g, "b").unwrap();
        // H(1, 1) is the north-west sample; H(2, 2) the south-middle one, clamped to 0.
        assert_eq!(b.height_nearest(1.0, 1.0), 4.0);
        assert_eq!(b.height_nearest(2.0, 2.0), 0.0);
        assert_eq!(b.height_nearest(3.4, 1.6), 3.0);
        assert_eq!(b.extent().x_max, 3.0);
    }

    #[test]
    fn real_dems_are_read_in_their_own_frames() {
        let j = real_dem("jacksboro").expect("jacksboro in ../shared/data");
        assert_eq!((j.cols(), j.rows(), j.cell_size()), (325, 345, 90.0));
        // Node-registered: the first sample is half a cell in from the corner.
        assert!((j.origin().0 - (731_749.219_465_799 + 45.0)).abs() < 1e-6);
        let c = real_dem("christmas").expect("christmas");
        assert_eq!((c.cols(), c.rows(), c.cell_size()), (1045, 879, 5.0));
        assert!((c.stats().max - 296.04).abs() < 0.01);
        let o = real_dem("olinda").expect("olinda");
        assert_eq!((o.cols(), o.rows()), (111, 111));
        let h = real_dem("hugo").expect("hugo");
        assert!(h.filled_cells() > 2000, "{}", h.filled_cells());
        assert!(real_dem("nope").is_err());
    }

    #[test]
    fn spso_christmas_matches_the_benchmark_grid() {
        let t = spso_christmas().expect("ChrismasTerrain.tif in ../shared/data");
        assert_eq!((t.cols(), t.rows()), (1045, 879));
        assert_eq!((t.extent().x_max, t.extent().y_max), (1045.0, 879.0));
        assert!(t.stats().min >= 0.0 && t.stats().max < 300.0);
    }
}
