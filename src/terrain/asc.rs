//! ESRI ASCII grid (`.asc`) reader.
//!
//! # Format accepted
//! A header of `key value` pairs (key and value on the same line), keys
//! case-insensitive and in any order:
//!
//! | key | |
//! |---|---|
//! | `ncols`, `nrows` | integers >= 2 |
//! | `xllcorner` or `xllcenter` | exactly one of them |
//! | `yllcorner` or `yllcenter` | exactly one of them |
//! | `cellsize`, or `dx` and `dy` | finite, > 0; `dx` must equal `dy` (square cells) |
//! | `nodata_value` | optional |
//!
//! Missing, duplicate or unknown keys are errors. The header ends at the
//! first token that parses as a number. `xllcorner` is the lower-left CORNER
//! of the lower-left cell, so the first sample centre is at
//! `xllcorner + cellsize / 2`; `xllcenter` is that centre itself (same for y).
//!
//! Then exactly `ncols * nrows` whitespace-separated values follow, wrapped
//! across lines in any way. The first value row is the NORTHERNMOST; rows are
//! flipped so that row 0 of the [`Terrain`] is the southernmost. Errors name
//! the value index (and its file row/column) and the line.
//!
//! # Limits
//! `ncols * nrows` is checked against [`ReadLimits::max_cells`] (and
//! [`MAX_CELLS_HARD`]) before anything is allocated, and reading stops with
//! an error once more than [`ReadLimits::max_bytes`] bytes were consumed.
//!
//! # NODATA
//! A value is NODATA when it equals `nodata_value` (compared as parsed f64,
//! and also after rounding both to f32, which absorbs writers that print the
//! value with a different precision), or when it is finite and `<= -1e30` (the usual
//! "-3.4e38" float32 fill, with or without a header key). A NaN or infinite
//! value is an error, unless the header's `nodata_value` is itself NaN or
//! that infinity, in which case it is NODATA. NODATA cells are never read as
//! ground: they are filled from their neighbours in repeated passes, each
//! NODATA cell with at least one valid 8-neighbour getting the mean of its
//! valid 8-neighbours as they were at the start of the pass (so the result
//! does not depend on scan order), until none remain. The number of filled
//! cells is reported by [`Terrain::filled_cells`]. A grid without any valid
//! cell is an error.

use std::io::{BufRead, ErrorKind};

use super::error::TerrainError;
use super::fill::fill_nodata;
use super::grid::{Terrain, MAX_CELLS_HARD};

/// Size limits applied while reading a DEM.
#[derive(Clone, Copy, Debug)]
pub struct ReadLimits {
    /// Largest accepted `ncols * nrows` (never more than [`MAX_CELLS_HARD`]).
    pub max_cells: usize,
    /// Largest accepted input size in bytes.
    pub max_bytes: usize,
}

impl Default for ReadLimits {
    /// 25 million cells, 512 MiB.
    fn default() -> Self {
        ReadLimits {
            max_cells: 25_000_000,
            max_bytes: 512 * 1024 * 1024,
        }
    }
}

/// Values at or below this are NODATA whatever the header says.
const NODATA_FLOOR: f64 = -1e30;

/// No valid token (key or number) is longer than this.
const MAX_TOKEN: usize = 128;

/// Header keys, for error messages.
const KEYS: &str =
    "ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, cellsize (or dx and dy), nodata_value";

/// Streams whitespace-separated tokens, counting lines and bytes.
struct Tokens<R> {
    reader: R,
    /// Current 1-based line.
    line: usize,
    bytes: usize,
    max_bytes: usize,
    /// The current token.
    tok: Vec<u8>,
    at_start: bool,
}

impl<R: BufRead> Tokens<R> {
    fn new(reader: R, max_bytes: usize) -> Self {
        Tokens {
            reader,
            line: 1,
            bytes: 0,
            max_bytes,
            tok: Vec::with_capacity(MAX_TOKEN),
            at_start: true,
        }
    }

    /// Reads the next token into `self.tok`; returns its line, or `None` at
    /// the end of the input.
    fn next_token(&mut self) -> Result<Option<usize>, TerrainError> {
        self.tok.clear();
        let mut tok_line = self.line;
        loop {
            let chunk = match self.reader.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(TerrainError::Io(e)),
            };
            if chunk.is_empty() {
                return Ok((!self.tok.is_empty()).then_some(tok_line));
            }
            let mut used = 0;
            if self.at_start {
                self.at_start = false;
                if chunk.starts_with(b"\xEF\xBB\xBF") {
                    used = 3; // UTF-8 byte order mark
                }
            }
            let mut done = false;
            let mut too_long = false;
            for &b in &chunk[used..] {
                if b.is_ascii_whitespace() {
                    if !self.tok.is_empty() {
                        done = true;
                        break;
                    }
                    if b == b'\n' {
                        self.line += 1;
                    }
                } else {
                    if self.tok.is_empty() {
                        tok_line = self.line;
                    }
                    if self.tok.len() >= MAX_TOKEN {
                        too_long = true;
                        break;
                    }
                    self.tok.push(b);
                }
                used += 1;
            }
            self.reader.consume(used);
            self.bytes = self.bytes.saturating_add(used);
            if self.bytes > self.max_bytes {
                return Err(TerrainError::TooManyBytes {
                    limit: self.max_bytes,
                });
            }
            if too_long {
                return Err(TerrainError::Data {
                    line: tok_line,
                    message: format!(
                        "token starting with {} is longer than {MAX_TOKEN} bytes",
                        self.shown()
                    ),
                });
            }
            if done {
                return Ok(Some(tok_line));
            }
        }
    }

    /// The current token as text, if it is UTF-8.
    fn text(&self) -> Option<&str> {
        std::str::from_utf8(&self.tok).ok()
    }

    /// The current token for error messages (quoted, escaped, shortened).
    fn shown(&self) -> String {
        let s = String::from_utf8_lossy(&self.tok);
        let short: String = s.chars().take(32).collect();
        if short.len() < s.len() {
            format!("{short:?}...")
        } else {
            format!("{short:?}")
        }
    }

    fn number(&self) -> Option<f64> {
        self.text().and_then(|t| t.parse::<f64>().ok())
    }
}

/// Parsed header values.
#[derive(Default)]
struct Header {
    ncols: Option<(u64, usize)>,
    nrows: Option<(u64, usize)>,
    /// (value, is_center, line)
    xll: Option<(f64, bool, usize)>,
    yll: Option<(f64, bool, usize)>,
    cellsize: Option<(f64, usize)>,
    dx: Option<(f64, usize)>,
    dy: Option<(f64, usize)>,
    nodata: Option<(f64, usize)>,
}

fn header_err(line: usize, message: impl Into<String>) -> TerrainError {
    TerrainError::Header {
        line,
        message: message.into(),
    }
}

fn data_err(line: usize, message: impl Into<String>) -> TerrainError {
    TerrainError::Data {
        line,
        message: message.into(),
    }
}

/// Reads an ESRI ASCII grid; see the module documentation for the rules.
pub fn read_asc<R: BufRead>(
    reader: R,
    name: &str,
    limits: &ReadLimits,
) -> Result<Terrain, TerrainError> {
    let mut toks = Tokens::new(reader, limits.max_bytes);
    let mut h = Header::default();

    // ---- header --------------------------------------------------------
    let mut keys_seen = 0usize;
    let first_value_line: Option<usize> = loop {
        let Some(line) = toks.next_token()? else {
            break None;
        };
        if toks.number().is_some() {
            break Some(line);
        }
        keys_seen += 1;
        let key = toks.text().map(str::to_ascii_lowercase).ok_or_else(|| {
            header_err(
                line,
                format!("header key {} is not valid text", toks.shown()),
            )
        })?;
        let shown_key = toks.shown();
        let known = matches!(
            key.as_str(),
            "ncols"
                | "nrows"
                | "xllcorner"
                | "xllcenter"
                | "yllcorner"
                | "yllcenter"
                | "cellsize"
                | "dx"
                | "dy"
                | "nodata_value"
        );
        if !known {
            return Err(header_err(
                line,
                format!("unknown header key {shown_key} (expected {KEYS})"),
            ));
        }
        let vline = toks.next_token()?;
        if vline != Some(line) {
            return Err(header_err(
                line,
                format!("header key {shown_key} has no value on its line"),
            ));
        }
        let dup = || header_err(line, format!("duplicate header key {shown_key}"));
        let number = |what: &str| {
            toks.number().ok_or_else(|| {
                header_err(
                    line,
                    format!("{what} must be a number, got {}", toks.shown()),
                )
            })
        };
        match key.as_str() {
            "ncols" | "nrows" => {
                let v = toks
                    .text()
                    .and_then(|t| t.parse::<u64>().ok())
                    .ok_or_else(|| {
                        header_err(
                            line,
                            format!("{key} must be a positive integer, got {}", toks.shown()),
                        )
                    })?;
                if v < 2 {
                    return Err(header_err(
                        line,
                        format!("{key} must be at least 2, got {v}"),
                    ));
                }
                let slot = if key == "ncols" {
                    &mut h.ncols
                } else {
                    &mut h.nrows
                };
                if slot.is_some() {
                    return Err(dup());
                }
                *slot = Some((v, line));
            }
            "xllcorner" | "xllcenter" | "yllcorner" | "yllcenter" => {
                let v = number(&key)?;
                if !v.is_finite() {
                    return Err(header_err(line, format!("{key} must be finite, got {v}")));
                }
                let is_center = key.ends_with("center");
                let slot = if key.starts_with('x') {
                    &mut h.xll
                } else {
                    &mut h.yll
                };
                if let Some((_, prev_center, _)) = slot {
                    let prev = if *prev_center { "center" } else { "corner" };
                    return Err(header_err(
                        line,
                        format!(
                            "duplicate header key {shown_key}: the {} origin was already given as {}ll{prev}",
                            &key[..1],
                            &key[..1]
                        ),
                    ));
                }
                *slot = Some((v, is_center, line));
            }
            _ => {
                // cellsize, dx, dy, nodata_value
                let v = number(&key)?;
                if key != "nodata_value" && !(v.is_finite() && v > 0.0) {
                    return Err(header_err(
                        line,
                        format!("{key} must be finite and positive, got {v}"),
                    ));
                }
                let slot = match key.as_str() {
                    "cellsize" => &mut h.cellsize,
                    "dx" => &mut h.dx,
                    "dy" => &mut h.dy,
                    _ => &mut h.nodata,
                };
                if slot.is_some() {
                    return Err(dup());
                }
                *slot = Some((v, line));
            }
        }
    };

    if keys_seen == 0 && first_value_line.is_none() {
        return Err(header_err(toks.line, "empty input: no ASCII grid header"));
    }
    let header_end = first_value_line.unwrap_or(toks.line);
    let missing = |what: &str| header_err(header_end, format!("header has no {what}"));
    let (ncols, _) = h.ncols.ok_or_else(|| missing("ncols"))?;
    let (nrows, _) = h.nrows.ok_or_else(|| missing("nrows"))?;
    let (xll, x_center, _) = h.xll.ok_or_else(|| missing("xllcorner or xllcenter"))?;
    let (yll, y_center, _) = h.yll.ok_or_else(|| missing("yllcorner or yllcenter"))?;
    let cell = match (h.cellsize, h.dx, h.dy) {
        (Some((c, _)), None, None) => c,
        (None, Some((dx, _)), Some((dy, line))) => {
            if dx != dy {
                return Err(header_err(
                    line,
                    format!(
                        "cells are not square (dx {dx}, dy {dy}); only square cells are supported"
                    ),
                ));
            }
            dx
        }
        (Some(_), Some((_, line)), _) | (Some(_), _, Some((_, line))) => {
            return Err(header_err(line, "both cellsize and dx/dy given"));
        }
        (None, Some((_, line)), None) => return Err(header_err(line, "dx given without dy")),
        (None, None, Some((_, line))) => return Err(header_err(line, "dy given without dx")),
        (None, None, None) => return Err(missing("cellsize")),
    };
    let nodata = h.nodata.map(|(v, _)| v);

    // ---- limits, before allocating ---------------------------------------
    let cells = u128::from(ncols) * u128::from(nrows);
    let limit = limits.max_cells.min(MAX_CELLS_HARD);
    if cells > limit as u128 {
        return Err(TerrainError::TooManyCells { cells, limit });
    }
    // Both fit in usize now (cells <= limit).
    let (ncols, nrows, cells) = (ncols as usize, nrows as usize, cells as usize);

    // ---- data ------------------------------------------------------------
    let Some(mut line) = first_value_line else {
        return Err(data_err(
            toks.line,
            format!("no data values after the header (expected {cells})"),
        ));
    };
    // Grow with the input rather than trusting the header with a big
    // allocation: start small and at most double, never past `cells`.
    let mut heights: Vec<f32> = Vec::with_capacity(cells.min(1 << 16));
    let is_nodata = |v: f64| match nodata {
        Some(nd) if nd.is_nan() => v.is_nan(),
        Some(nd) => v == nd || (v as f32) == (nd as f32) || (v.is_finite() && v <= NODATA_FLOOR),
        None => v.is_finite() && v <= NODATA_FLOOR,
    };
    loop {
        // The first value is already in `toks.tok`.
        let index = heights.len();
        let v = toks.number().ok_or_else(|| {
            data_err(
                line,
                format!(
                    "value {} (file row {}, column {}) is not a number: {}",
                    index + 1,
                    index / ncols + 1,
                    index % ncols + 1,
                    toks.shown()
                ),
            )
        })?;
        if heights.len() == heights.capacity() {
            let len = heights.len();
            heights.reserve_exact(len.max(1).min(cells - len));
        }
        if is_nodata(v) {
            heights.push(f32::NAN);
        } else if !v.is_finite() || v.abs() > f64::from(f32::MAX) {
            return Err(data_err(
                line,
                format!(
                    "value {} (file row {}, column {}) is not a finite height: {}",
                    index + 1,
                    index / ncols + 1,
                    index % ncols + 1,
                    toks.shown()
                ),
            ));
        } else {
            heights.push(v as f32);
        }
        match toks.next_token()? {
            Some(l) => {
                line = l;
                if heights.len() == cells {
                    return Err(data_err(
                        line,
                        format!(
                            "too many values: expected {cells} ({ncols} x {nrows}), found another one: {}",
                            toks.shown()
                        ),
                    ));
                }
            }
            None => break,
        }
    }
    if heights.len() < cells {
        return Err(data_err(
            toks.line,
            format!(
                "too few values: expected {cells} ({ncols} x {nrows}), got {} before the end of the input",
                heights.len()
            ),
        ));
    }

    // ---- north-first rows -> south-first rows ------------------------------
    for r in 0..nrows / 2 {
        let (top, bottom) = heights.split_at_mut((nrows - 1 - r) * ncols);
        top[r * ncols..(r + 1) * ncols].swap_with_slice(&mut bottom[..ncols]);
    }
    let filled = fill_nodata(ncols, nrows, &mut heights)?;

    let half = cell / 2.0;
    let origin = (
        if x_center { xll } else { xll + half },
        if y_center { yll } else { yll + half },
    );
    // File rows run north first.
    let terrain = Terrain::new(name, ncols, nrows, cell, origin, heights)
        .map_err(|e| e.in_file(ncols, nrows, true, false))?;
    Ok(terrain.with_filled_cells(filled))
}

/// Parses an ESRI ASCII grid held in memory; see [`read_asc`].
pub fn parse_asc(text: &str, name: &str, limits: &ReadLimits) -> Result<Terrain, TerrainError> {
    if text.len() > limits.max_bytes {
        return Err(TerrainError::TooManyBytes {
            limit: limits.max_bytes,
        });
    }
    read_asc(text.as_bytes(), name, limits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// The shared data directory: `../shared/data` from the main crate,
    /// `../../shared/data` from a helper crate.
    fn data_dir() -> PathBuf {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        for rel in ["../shared/data", "../../shared/data"] {
            let dir = root.join(rel);
            if dir.join("README.md").is_file() {
                return dir;
            }
        }
        panic!("shared test data not found next to {}", root.display());
    }

    fn read(file: &str) -> Terrain {
        let f = std::fs::File::open(data_dir().join(file)).unwrap();
        read_asc(std::io::BufReader::new(f), file, &ReadLimits::default()).unwrap()
    }

    fn parse(text: &str) -> Result<Terrain, TerrainError> {
        parse_asc(text, "t", &ReadLimits::default())
    }

    const SMALL: &str = "ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 5 6\n";

    #[test]
    fn jacksboro_utm() {
        let t = read("jacksboro_fault_dem_utm16n_90m.asc");
        assert_eq!((t.cols(), t.rows(), t.cell_size()), (325, 345, 90.0));
        let s = t.stats();
        assert!((s.min - 242.5).abs() < 0.1, "{s:?}");
        assert!((s.max - 1072.2).abs() < 0.1, "{s:?}");
        assert_eq!(t.filled_cells(), 0);
        let (ox, oy) = t.origin();
        assert!((ox - (731749.219465799 + 45.0)).abs() < 1e-6);
        assert!((oy - (4037366.162225269 + 45.0)).abs() < 1e-6);
        // First data row ("402.38 400.46 397.31 ...") is the NORTH row.
        let north = t.rows() - 1;
        assert_eq!(t.height(0, north), 402.38);
        assert_eq!(t.height(1, north), 400.46);
        assert_eq!(t.height(2, north), 397.31);
        let e = t.extent();
        assert_eq!(t.height_at(e.x_min, e.y_max), f64::from(402.38f32));
        // And the last data row is row 0.
        let text =
            std::fs::read_to_string(data_dir().join("jacksboro_fault_dem_utm16n_90m.asc")).unwrap();
        let last: Vec<f32> = text
            .split_whitespace()
            .rev()
            .take(325)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(t.height(324, 0), last[0]);
        assert_eq!(t.height(0, 0), last[324]);
    }

    #[test]
    fn hugo_site_nodata_is_filled() {
        let t = read("hugo_site.asc");
        assert_eq!((t.cols(), t.rows(), t.cell_size()), (76, 55, 10.0));
        assert_eq!(t.origin(), (5.0, 5.0));
        assert_eq!(t.filled_cells(), 2028);
        assert!(t.heights().iter().all(|&h| h != -9999.0));
        let s = t.stats();
        assert!(s.min >= 1660.0 && s.max <= 1711.0, "{s:?}");
        assert_eq!((s.min, s.max), (1660.0, 1711.0));
    }

    #[test]
    fn jacksboro_geographic_parses() {
        let t = read("jacksboro_fault_dem.asc");
        assert_eq!((t.cols(), t.rows()), (403, 344));
        assert!((t.cell_size() - 0.000_833_333_333_333_333_4).abs() < 1e-15);
        assert!((t.origin().0 - (-84.41375 + t.cell_size() / 2.0)).abs() < 1e-12);
        assert_eq!((t.stats().min, t.stats().max), (236.0, 1076.0));
    }

    #[test]
    fn small_grid_orientation_and_origin() {
        let t = parse(SMALL).unwrap();
        assert_eq!((t.cols(), t.rows()), (3, 2));
        assert_eq!(t.origin(), (105.0, 205.0));
        assert_eq!(t.heights(), &[4.0, 5.0, 6.0, 1.0, 2.0, 3.0]);
        assert_eq!(t.name(), "t");
        // Odd row count: middle row stays.
        let t = parse("ncols 2 \n nrows 3\nxllcenter 0\nyllcenter 0\ncellsize 1\n1 2\n3 4\n5 6")
            .unwrap();
        assert_eq!(t.heights(), &[5.0, 6.0, 3.0, 4.0, 1.0, 2.0]);
    }

    #[test]
    fn header_variants_accepted() {
        let t =
            parse("NCOLS 2\nnRoWs 2\nCellSize 2.5\nXLLCENTER 10\nYllCenter -20\n1 2 3 4").unwrap();
        assert_eq!(t.origin(), (10.0, -20.0));
        assert_eq!(t.cell_size(), 2.5);
        // Mixed corner/center, dx/dy, CRLF, tabs, BOM, values wrapped oddly.
        let t = parse(
            "\u{feff}ncols\t2\r\nnrows 2\r\nxllcorner 0\r\nyllcenter 7\r\ndx 2\r\ndy 2\r\n1\r\n2 3\r\n\r\n4\r\n",
        )
        .unwrap();
        assert_eq!(t.origin(), (1.0, 7.0));
        assert_eq!(t.heights(), &[3.0, 4.0, 1.0, 2.0]);
        // Header value on the same line as the first data.
        let t = parse("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1 1 2\n3 4").unwrap();
        assert_eq!(t.heights(), &[3.0, 4.0, 1.0, 2.0]);
        // Exponents and signs.
        let t = parse("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1e2 -2.5 +3 .5")
            .unwrap();
        assert_eq!(t.heights(), &[3.0, 0.5, 100.0, -2.5]);
    }

    #[track_caller]
    fn header_error(text: &str, needle: &str) {
        match parse(text) {
            Err(e @ TerrainError::Header { .. }) => {
                assert!(e.to_string().contains(needle), "{e} lacks {needle:?}")
            }
            other => panic!("expected header error containing {needle:?}, got {other:?}"),
        }
    }

    #[track_caller]
    fn data_error(text: &str, needle: &str) {
        match parse(text) {
            Err(e @ TerrainError::Data { .. }) => {
                assert!(e.to_string().contains(needle), "{e} lacks {needle:?}")
            }
            other => panic!("expected data error containing {needle:?}, got {other:?}"),
        }
    }

    #[test]
    fn malformed_headers() {
        header_error("", "empty input");
        header_error("   \n\n\t ", "empty input");
        header_error(&SMALL.replace("ncols 3\n", ""), "no ncols");
        header_error(&SMALL.replace("nrows 2\n", ""), "no nrows");
        header_error(
            &SMALL.replace("xllcorner 100\n", ""),
            "no xllcorner or xllcenter",
        );
        header_error(&SMALL.replace("cellsize 10\n", ""), "no cellsize");
        header_error(
            &SMALL.replace("nrows 2\n", "nrows 2\nNROWS 2\n"),
            "duplicate header key \"NROWS\"",
        );
        header_error(
            &SMALL.replace("cellsize 10\n", "cellsize 10\nxllcenter 3\n"),
            "duplicate header key \"xllcenter\"",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize -10"),
            "cellsize must be finite and positive",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize 0"),
            "cellsize must be finite and positive",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize inf"),
            "cellsize must be finite and positive",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize ten"),
            "cellsize must be a number",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize"),
            "no value on its line",
        );
        header_error(&SMALL.replace("ncols 3", "ncols 3.5"), "positive integer");
        header_error(&SMALL.replace("ncols 3", "ncols -3"), "positive integer");
        header_error(&SMALL.replace("ncols 3", "ncols 1"), "at least 2");
        header_error(
            &SMALL.replace("xllcorner 100", "xllcorner nan"),
            "must be finite",
        );
        header_error(
            &SMALL.replace("nrows 2\n", "nrows 2\nbyteorder lsbfirst\n"),
            "unknown header key \"byteorder\"",
        );
        header_error(&SMALL.replace("cellsize 10", "dx 10\ndy 20"), "not square");
        header_error(
            &SMALL.replace("cellsize 10", "dx 10"),
            "dx given without dy",
        );
        header_error(
            &SMALL.replace("cellsize 10", "cellsize 10\ndx 10\ndy 10"),
            "both cellsize and dx/dy",
        );
        // The error says where.
        match parse(&SMALL.replace("nrows 2\n", "nrows 2\nfoo 1\n")) {
            Err(TerrainError::Header { line, .. }) => assert_eq!(line, 3),
            other => panic!("{other:?}"),
        }
        data_error(
            "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
            "no data values",
        );
    }

    #[test]
    fn malformed_data() {
        data_error(
            &SMALL.replace("4 5 6", "4 x5 6"),
            "value 5 (file row 2, column 2) is not a number: \"x5\"",
        );
        match parse(&SMALL.replace("4 5 6", "4 x5 6")) {
            Err(TerrainError::Data { line, .. }) => assert_eq!(line, 8),
            other => panic!("{other:?}"),
        }
        data_error(
            &SMALL.replace("4 5 6", "4 5"),
            "too few values: expected 6 (3 x 2), got 5",
        );
        data_error(
            &SMALL.replace("4 5 6", "4 5 6 7"),
            "too many values: expected 6",
        );
        data_error(
            &SMALL.replace("4 5 6", "4 NaN 6"),
            "value 5 (file row 2, column 2) is not a finite height: \"NaN\"",
        );
        data_error(&SMALL.replace("4 5 6", "4 inf 6"), "not a finite height");
        data_error(
            &SMALL.replace("4 5 6", "4 -infinity 6"),
            "not a finite height",
        );
        data_error(&SMALL.replace("4 5 6", "4 1e39 6"), "not a finite height");
        data_error(
            &SMALL.replace("4 5 6", "4 5 6\n\u{7f}\u{0}garbage"),
            "too many values",
        );
        data_error(
            &SMALL.replace("4 5 6", &format!("4 5 {}", "9".repeat(500))),
            "longer than 128 bytes",
        );
        // Invalid UTF-8 never panics.
        let mut bytes = SMALL.as_bytes().to_vec();
        let at = bytes.len() - 2;
        bytes[at] = 0xff;
        assert!(matches!(
            read_asc(&bytes[..], "b", &ReadLimits::default()),
            Err(TerrainError::Data { .. })
        ));
    }

    #[test]
    fn limits_fail_fast() {
        let huge = "ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n";
        let e = parse(huge).unwrap_err();
        assert!(
            matches!(
                e,
                TerrainError::TooManyCells {
                    cells: 10_000_000_000,
                    limit: 25_000_000
                }
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "grid has 10000000000 cells, more than the limit of 25000000"
        );
        assert!(e.is_limit());
        // u64-sized dimensions cannot overflow.
        let e = parse(&huge.replace("100000", "18446744073709551615")).unwrap_err();
        assert!(matches!(e, TerrainError::TooManyCells { .. }), "{e}");
        // Custom limits.
        let tiny = ReadLimits {
            max_cells: 5,
            max_bytes: 1 << 20,
        };
        assert!(matches!(
            parse_asc(SMALL, "t", &tiny),
            Err(TerrainError::TooManyCells { cells: 6, limit: 5 })
        ));
        let short = ReadLimits {
            max_cells: 100,
            max_bytes: 40,
        };
        let e = parse_asc(SMALL, "t", &short).unwrap_err();
        assert_eq!(e.to_string(), "input is larger than the limit of 40 bytes");
        let e = read_asc(SMALL.as_bytes(), "t", &short).unwrap_err();
        assert!(matches!(e, TerrainError::TooManyBytes { limit: 40 }), "{e}");
        // An endless stream stops at the byte limit.
        let head = SMALL.replace("6\n", "6 ");
        let endless = std::io::Read::chain(head.as_bytes(), std::io::repeat(b' '));
        let e = read_asc(
            std::io::BufReader::new(endless),
            "t",
            &ReadLimits {
                max_cells: 100,
                max_bytes: 1 << 16,
            },
        )
        .unwrap_err();
        assert!(
            matches!(e, TerrainError::TooManyBytes { limit: 65536 }),
            "{e}"
        );
        // Exactly at the limit is fine.
        let exact = ReadLimits {
            max_cells: 6,
            max_bytes: SMALL.len(),
        };
        assert!(parse_asc(SMALL, "t", &exact).is_ok());
    }

    #[test]
    fn nodata_handling() {
        // All NODATA.
        let all = SMALL.replace("1 2 3\n4 5 6", "-9999 -9999 -9999\n-9999 -9999.0 -9999e0");
        assert!(matches!(
            parse(&all),
            Err(TerrainError::NoValidCells { cells: 6 })
        ));
        // One hole in the middle of a 3 x 3 grid gets the mean of 8 neighbours.
        let t = parse("ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\nnodata_value -1\n1 2 3\n4 -1 6\n7 8 9").unwrap();
        assert_eq!(t.filled_cells(), 1);
        assert_eq!(t.height(1, 1), 5.0);
        // f32-rounded and float32-min fills, also without a header key.
        let t = parse(
            "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -3.4028234663852886e+38\n-3.40282e+38 2\n4 -3.4028235e38",
        )
        .unwrap();
        assert_eq!(t.filled_cells(), 2);
        assert_eq!(t.heights(), &[4.0, 3.0, 3.0, 2.0]);
        let t =
            parse("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n-1e38 2\n4 6").unwrap();
        assert_eq!(t.filled_cells(), 1);
        assert_eq!(t.height(0, 1), 4.0);
        // A NaN NODATA value makes NaN cells NODATA.
        let t = parse(
            "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nnodata_value nan\nNaN 2\n4 6",
        )
        .unwrap();
        assert_eq!(t.filled_cells(), 1);
        // Without a NODATA key, -9999 is an ordinary height.
        let t =
            parse("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n-9999 2\n4 6").unwrap();
        assert_eq!((t.filled_cells(), t.stats().min), (0, -9999.0));
    }

    #[test]
    fn heights_outside_the_physical_range_name_the_file_cell() {
        // File row 1 is the northernmost, so the offender is grid row 1.
        let e = parse("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 9001\n4 5 6")
            .unwrap_err();
        assert!(
            matches!(
                e,
                TerrainError::HeightOutOfRange {
                    cell: crate::terrain::Cell::File { row: 1, column: 3 },
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("file row 1, column 3"), "{e}");
        // A NODATA cell is filled first and never counts.
        let t = parse("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nnodata_value 99999\n99999 2\n4 6")
            .unwrap();
        assert_eq!(t.filled_cells(), 1);
    }
}
