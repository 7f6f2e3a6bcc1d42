//! A minimal TIFF writer for hand-made test files (compiled for tests only).

use super::lzw;
use crate::terrain::grid::Terrain;

#[derive(Clone)]
pub(super) enum Val {
    Short(Vec<u16>),
    Long(Vec<u32>),
    Double(Vec<f64>),
    Ascii(String),
}

/// A little-endian classic TIFF: header, the chunks, then the IFD with
/// its out-of-line values. Strip/tile offsets and byte counts are added.
pub(super) fn tiff_file(mut tags: Vec<(u16, Val)>, chunks: &[Vec<u8>], tiled: bool) -> Vec<u8> {
    let mut out = b"II*\0\0\0\0\0".to_vec();
    let mut offsets = Vec::new();
    for c in chunks {
        offsets.push(out.len() as u32);
        out.extend_from_slice(c);
    }
    let (off_tag, count_tag) = if tiled { (324, 325) } else { (273, 279) };
    tags.push((off_tag, Val::Long(offsets)));
    tags.push((
        count_tag,
        Val::Long(chunks.iter().map(|c| c.len() as u32).collect()),
    ));
    tags.sort_by_key(|t| t.0);
    if out.len() % 2 == 1 {
        out.push(0);
    }
    let ifd = out.len();
    out[4..8].copy_from_slice(&(ifd as u32).to_le_bytes());
    let mut extra_at = ifd + 2 + 12 * tags.len() + 4;
    let mut extra = Vec::new();
    out.extend_from_slice(&(tags.len() as u16).to_le_bytes());
    for (tag, v) in &tags {
        let (typ, count, bytes): (u16, usize, Vec<u8>) = match v {
            Val::Short(s) => (3, s.len(), s.iter().flat_map(|x| x.to_le_bytes()).collect()),
            Val::Long(s) => (4, s.len(), s.iter().flat_map(|x| x.to_le_bytes()).collect()),
            Val::Double(s) => (
                12,
                s.len(),
                s.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Val::Ascii(s) => {
                let mut b = s.as_bytes().to_vec();
                b.push(0);
                (2, b.len(), b)
            }
        };
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&typ.to_le_bytes());
        out.extend_from_slice(&(count as u32).to_le_bytes());
        if bytes.len() <= 4 {
            let mut b = bytes.clone();
            b.resize(4, 0);
            out.extend_from_slice(&b);
        } else {
            out.extend_from_slice(&(extra_at as u32).to_le_bytes());
            extra.extend_from_slice(&bytes);
            extra_at += bytes.len();
            if extra_at % 2 == 1 {
                extra.push(0);
                extra_at += 1;
            }
        }
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&extra);
    out
}

/// Pixel type of a hand-made raster: (bits, SampleFormat, encoder).
#[derive(Clone, Copy)]
pub(super) enum Px {
    U8,
    I16,
    U16,
    I32,
    F32,
    F64,
}

impl Px {
    pub(super) fn bits_format(self) -> (u16, u16) {
        match self {
            Px::U8 => (8, 1),
            Px::I16 => (16, 2),
            Px::U16 => (16, 1),
            Px::I32 => (32, 2),
            Px::F32 => (32, 3),
            Px::F64 => (64, 3),
        }
    }

    pub(super) fn encode(self, v: f64) -> Vec<u8> {
        match self {
            Px::U8 => vec![v as u8],
            Px::I16 => (v as i16).to_le_bytes().to_vec(),
            Px::U16 => (v as u16).to_le_bytes().to_vec(),
            Px::I32 => (v as i32).to_le_bytes().to_vec(),
            Px::F32 => (v as f32).to_le_bytes().to_vec(),
            Px::F64 => v.to_le_bytes().to_vec(),
        }
    }
}

/// Base tags of a single-band image.
pub(super) fn base_tags(cols: u32, rows: u32, px: Px, compression: u16) -> Vec<(u16, Val)> {
    let (bits, format) = px.bits_format();
    vec![
        (256, Val::Long(vec![cols])),
        (257, Val::Long(vec![rows])),
        (258, Val::Short(vec![bits])),
        (259, Val::Short(vec![compression])),
        (262, Val::Short(vec![1])),
        (277, Val::Short(vec![1])),
        (339, Val::Short(vec![format])),
    ]
}

/// Tie point (1000, 2000) at pixel (0, 0), 10 m pixels, WGS 84 / UTM 16N.
pub(super) fn geo_tags() -> Vec<(u16, Val)> {
    vec![
        (33550, Val::Double(vec![10.0, 10.0, 0.0])),
        (33922, Val::Double(vec![0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0])),
        (
            34735,
            Val::Short(vec![
                1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32616,
            ]),
        ),
    ]
}

/// File pixel value of the test rasters (file row 0 = north).
pub(super) fn pattern(c: usize, r: usize) -> f64 {
    (10 + c * 3 + r * 7) as f64
}

/// A strip-organised raster of `pattern` with 2 rows per strip.
pub(super) fn strips(
    cols: usize,
    rows: usize,
    px: Px,
    extra: Vec<(u16, Val)>,
    value: impl Fn(usize, usize) -> f64,
) -> Vec<u8> {
    let mut tags = base_tags(cols as u32, rows as u32, px, 1);
    tags.push((278, Val::Long(vec![2])));
    tags.extend(extra);
    let chunks: Vec<Vec<u8>> = (0..rows)
        .step_by(2)
        .map(|r0| {
            let mut chunk = Vec::new();
            for r in r0..(r0 + 2).min(rows) {
                for c in 0..cols {
                    chunk.extend(px.encode(value(c, r)));
                }
            }
            chunk
        })
        .collect();
    tiff_file(tags, &chunks, false)
}

/// PackBits literal runs of at most 128 bytes.
pub(super) fn packbits(data: &[u8]) -> Vec<u8> {
    data.chunks(128)
        .flat_map(|c| std::iter::once((c.len() - 1) as u8).chain(c.iter().copied()))
        .collect()
}

/// A tiled raster of `pattern` (16 x 16 tiles, edge tiles padded).
pub(super) fn tiles(cols: usize, rows: usize, px: Px, compression: u16) -> Vec<u8> {
    let mut tags = base_tags(cols as u32, rows as u32, px, compression);
    tags.push((322, Val::Long(vec![16])));
    tags.push((323, Val::Long(vec![16])));
    tags.extend(geo_tags());
    let mut chunks = Vec::new();
    for tr in 0..rows.div_ceil(16) {
        for tc in 0..cols.div_ceil(16) {
            let mut raw = Vec::new();
            for r in tr * 16..tr * 16 + 16 {
                for c in tc * 16..tc * 16 + 16 {
                    let v = if r < rows && c < cols {
                        pattern(c, r)
                    } else {
                        0.0
                    };
                    raw.extend(px.encode(v));
                }
            }
            chunks.push(match compression {
                32773 => packbits(&raw),
                5 => lzw::encode_literal(&raw),
                // ZSTD (50000), as GDAL writes it: one zstd frame a tile.
                50000 => zstd::encode_all(&raw[..], 3).unwrap(),
                _ => raw,
            });
        }
    }
    tiff_file(tags, &chunks, true)
}

#[track_caller]
pub(super) fn check_pattern(t: &Terrain, cols: usize, rows: usize) {
    assert_eq!((t.cols(), t.rows()), (cols, rows));
    for r in 0..rows {
        for c in 0..cols {
            assert_eq!(
                f64::from(t.height(c, rows - 1 - r)),
                pattern(c, r),
                "file ({c}, {r})"
            );
        }
    }
}
