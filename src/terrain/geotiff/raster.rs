//! Reading tags and raster chunks through the `tiff` crate: error mapping,
//! the panic guard, and the LZW fallback for rasters the crate rejects.

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use tiff::decoder::{Decoder, DecodingResult};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

use super::lzw;
use super::{invalid, unsupported};
use crate::terrain::error::TerrainError;

pub(super) fn tiff_error(context: &str, e: TiffError) -> TerrainError {
    match e {
        TiffError::UnsupportedError(u) => unsupported(format!("{context}: {u}")),
        TiffError::LimitsExceeded => invalid(format!(
            "{context}: a strip, tile or tag is larger than the file or the cell limit allows"
        )),
        other => invalid(format!("{context}: {other}")),
    }
}

/// Runs a step of the `tiff` decoder, turning a panic inside it (a decoder
/// bug on hostile input) into an error rather than taking the caller down.
pub(super) fn guarded<T>(
    context: &str,
    f: impl FnOnce() -> Result<T, TiffError>,
) -> Result<T, TerrainError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(tiff_error(context, e)),
        Err(_) => Err(invalid(format!(
            "{context}: the TIFF decoder failed (corrupt file)"
        ))),
    }
}

/// A tag's numbers as f64, whatever numeric type the writer used.
pub(super) fn numbers(v: tiff::decoder::ifd::Value) -> Option<Vec<f64>> {
    use tiff::decoder::ifd::Value as V;
    fn one(v: &V) -> Option<f64> {
        Some(match *v {
            V::Double(x) => x,
            V::Float(x) => f64::from(x),
            V::Byte(x) => f64::from(x),
            V::Short(x) => f64::from(x),
            V::Unsigned(x) => f64::from(x),
            V::SignedShort(x) => f64::from(x),
            V::Signed(x) => f64::from(x),
            _ => return None,
        })
    }
    match v {
        V::List(items) => items.iter().map(one).collect(),
        other => one(&other).map(|x| vec![x]),
    }
}

/// Reads an optional tag through the guard; a tag that is present but
/// unreadable is an error naming it.
pub(super) fn tag<T>(
    decoder: &mut Decoder<Cursor<&[u8]>>,
    tag: Tag,
    what: &str,
    convert: impl FnOnce(tiff::decoder::ifd::Value) -> Option<T>,
) -> Result<Option<T>, TerrainError> {
    let context = format!("reading {what}");
    match guarded(&context, || decoder.find_tag(tag))? {
        None => Ok(None),
        Some(v) => convert(v)
            .map(Some)
            .ok_or_else(|| invalid(format!("{what} has values of the wrong type"))),
    }
}

/// Decodes an LZW-compressed raster with [`lzw::decode_image`] after the
/// `tiff` crate failed on it; `None` when the file is not LZW or that fails
/// too (the caller then reports the crate's error).
pub(super) fn lzw_fallback(
    decoder: &mut Decoder<Cursor<&[u8]>>,
    bytes: &[u8],
    width: u32,
    height: u32,
    color: &ColorType,
) -> Option<DecodingResult> {
    let mut short = |t: Tag, default: u16| match tag(decoder, t, "", |v| v.into_u16().ok()) {
        Ok(v) => Some(v.unwrap_or(default)),
        Err(_) => None,
    };
    if short(Tag::Compression, 1)? != 5 {
        return None;
    }
    let predictor = short(Tag::Predictor, 1)?;
    let format = short(Tag::SampleFormat, 1)?;
    let bits = color.bit_depth();
    let mut long = |t: Tag| tag(decoder, t, "", |v| v.into_u32().ok()).ok().flatten();
    let tiled = long(Tag::TileWidth).is_some();
    let (chunk_w, chunk_h) = if tiled {
        (long(Tag::TileWidth)?, long(Tag::TileLength)?)
    } else {
        (width, long(Tag::RowsPerStrip).unwrap_or(height).min(height))
    };
    let (off_tag, count_tag) = if tiled {
        (Tag::TileOffsets, Tag::TileByteCounts)
    } else {
        (Tag::StripOffsets, Tag::StripByteCounts)
    };
    let mut vec = |t: Tag| {
        tag(decoder, t, "", |v| v.into_u64_vec().ok())
            .ok()
            .flatten()
    };
    let layout = lzw::Layout {
        width: width as usize,
        height: height as usize,
        chunk_w: chunk_w as usize,
        chunk_h: chunk_h as usize,
        tiled,
        sample_bytes: usize::from(bits / 8),
        big_endian: bytes.starts_with(b"MM"),
        predictor,
        offsets: vec(off_tag)?,
        counts: vec(count_tag)?,
    };
    let raw = lzw::decode_image(bytes, &layout).ok()?;
    fn typed<const N: usize, T>(raw: &[u8], f: fn([u8; N]) -> T) -> Vec<T> {
        raw.chunks_exact(N)
            .map(|c| {
                let mut a = [0u8; N];
                a.copy_from_slice(c);
                f(a)
            })
            .collect()
    }
    Some(match (bits, format) {
        (8, 1) => DecodingResult::U8(raw),
        (8, 2) => DecodingResult::I8(typed(&raw, i8::from_ne_bytes)),
        (16, 1) => DecodingResult::U16(typed(&raw, u16::from_ne_bytes)),
        (16, 2) => DecodingResult::I16(typed(&raw, i16::from_ne_bytes)),
        (32, 1) => DecodingResult::U32(typed(&raw, u32::from_ne_bytes)),
        (32, 2) => DecodingResult::I32(typed(&raw, i32::from_ne_bytes)),
        (32, 3) => DecodingResult::F32(typed(&raw, f32::from_ne_bytes)),
        (64, 3) => DecodingResult::F64(typed(&raw, f64::from_ne_bytes)),
        _ => return None,
    })
}
