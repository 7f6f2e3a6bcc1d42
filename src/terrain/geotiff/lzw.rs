//! Fallback decoding of LZW-compressed rasters.
//!
//! `tiff` 0.11.x rejects some valid LZW chunks with "no lzw end code found"
//! (image-rs/image-tiff issue #395: its reader treats a `NoProgress` status
//! of `weezl` as an error when the output buffer fills just before the end
//! code; it hits tiled files such as GDAL's default LZW COGs). When the
//! crate's decoder fails on an LZW file, the reader decodes the chunks here
//! instead: TIFF LZW (MSB first, early change), then the predictor
//! (1 none, 2 horizontal, 3 floating point) and the byte order, like libtiff,
//! which stops at the chunk's size rather than requiring the end code.

/// Where the chunks are and how their samples are stored.
pub(super) struct Layout {
    /// Image size in pixels.
    pub width: usize,
    pub height: usize,
    /// Chunk size in pixels (strips: `width` × rows per strip).
    pub chunk_w: usize,
    pub chunk_h: usize,
    /// True for tiles (edge tiles padded to the full tile size); strips
    /// stop at the image's last row.
    pub tiled: bool,
    /// Bytes per sample (1, 2, 4, 8).
    pub sample_bytes: usize,
    /// File byte order.
    pub big_endian: bool,
    /// TIFF Predictor tag (1, 2 or 3).
    pub predictor: u16,
    /// Chunk byte offsets and lengths in the file.
    pub offsets: Vec<u64>,
    pub counts: Vec<u64>,
}

const CLEAR: u16 = 256;
const EOI: u16 = 257;

/// Decodes one TIFF LZW stream into `out` (cleared first), stopping after
/// `want` bytes or at the end code. Fewer than `want` bytes is an error.
pub(super) fn decode(data: &[u8], want: usize, out: &mut Vec<u8>) -> Result<(), String> {
    out.clear();
    out.reserve(want.min(1 << 24));
    // Table entries 258.. as (start, len) of their string inside `out`: each
    // new string is the previous output string plus the next output byte,
    // which is exactly where they sit in `out`.
    let mut table: Vec<(usize, usize)> = Vec::with_capacity(4096);
    let (mut bit, total_bits) = (0usize, data.len() * 8);
    let mut width = 9u32;
    let mut last: Option<(usize, usize)> = None;
    while out.len() < want {
        if bit + width as usize > total_bits {
            return Err(format!("LZW data ends after {} of {want} bytes", out.len()));
        }
        let mut code = 0u16;
        for _ in 0..width {
            let b = (data[bit >> 3] >> (7 - (bit & 7))) & 1;
            code = (code << 1) | u16::from(b);
            bit += 1;
        }
        if code == CLEAR {
            table.clear();
            width = 9;
            last = None;
            continue;
        }
        if code == EOI {
            break;
        }
        let start = out.len();
        let next = 258 + table.len();
        match last {
            None => {
                if code > 255 {
                    return Err(format!("LZW code {code} right after a clear code"));
                }
                out.push(code as u8);
            }
            Some((lp, ll)) => {
                let c = usize::from(code);
                if c < 256 {
                    out.push(code as u8);
                } else if c < next {
                    let (p, l) = table[c - 258];
                    out.extend_from_within(p..p + l);
                } else if c == next {
                    // The string being defined: previous + its first byte.
                    out.extend_from_within(lp..lp + ll);
                    out.push(out[lp]);
                } else {
                    return Err(format!("invalid LZW code {code} (next is {next})"));
                }
                if next < 4096 {
                    table.push((lp, ll + 1));
                }
            }
        }
        last = Some((start, out.len() - start));
        // Early change: widen one code before the table needs it.
        if 258 + table.len() + 1 >= (1 << width) && width < 12 {
            width += 1;
        }
    }
    if out.len() < want {
        return Err(format!("LZW data ends after {} of {want} bytes", out.len()));
    }
    out.truncate(want);
    Ok(())
}

/// Undoes the predictor of one chunk row (`w` samples, file bytes) and
/// writes its samples in native byte order to `dst`.
fn unpredict_row(row: &mut [u8], w: usize, l: &Layout, dst: &mut [u8]) {
    let n = l.sample_bytes;
    if l.predictor == 3 {
        // Floating point: byte-wise differences, bytes of a sample spread
        // over `n` planes, most significant first.
        for i in 1..row.len() {
            row[i] = row[i].wrapping_add(row[i - 1]);
        }
        for (j, s) in dst.chunks_exact_mut(n).enumerate() {
            for (k, b) in s.iter_mut().enumerate() {
                *b = row[k * w + j]; // big-endian order
            }
            if cfg!(target_endian = "little") {
                s.reverse();
            }
        }
        return;
    }
    // Native byte order first.
    for (s, d) in row.chunks_exact(n).zip(dst.chunks_exact_mut(n)) {
        d.copy_from_slice(s);
        if l.big_endian != cfg!(target_endian = "big") {
            d.reverse();
        }
    }
    if l.predictor == 2 {
        macro_rules! add {
            ($t:ty) => {{
                let mut prev: $t = 0;
                for d in dst.chunks_exact_mut(n) {
                    let mut a = [0u8; std::mem::size_of::<$t>()];
                    a.copy_from_slice(d);
                    let v = <$t>::from_ne_bytes(a).wrapping_add(prev);
                    d.copy_from_slice(&v.to_ne_bytes());
                    prev = v;
                }
            }};
        }
        match n {
            1 => add!(u8),
            2 => add!(u16),
            4 => add!(u32),
            _ => add!(u64),
        }
    }
}

/// Decodes every chunk of the image into native-endian sample bytes, row
/// major from the first (top) file row.
pub(super) fn decode_image(file: &[u8], l: &Layout) -> Result<Vec<u8>, String> {
    let n = l.sample_bytes;
    if !matches!(n, 1 | 2 | 4 | 8)
        || !matches!(l.predictor, 1..=3)
        || l.chunk_w == 0
        || l.chunk_h == 0
    {
        return Err("unsupported sample size or predictor".to_string());
    }
    let across = l.width.div_ceil(l.chunk_w);
    let down = l.height.div_ceil(l.chunk_h);
    if l.offsets.len() != across * down || l.counts.len() != l.offsets.len() {
        return Err(format!(
            "{} chunks for a {} x {} grid of chunks",
            l.offsets.len(),
            across,
            down
        ));
    }
    let row_bytes = l.width * n;
    let mut image = vec![0u8; row_bytes * l.height];
    let mut raw = Vec::new();
    let mut samples = vec![0u8; l.chunk_w * n];
    for (i, (&off, &len)) in l.offsets.iter().zip(&l.counts).enumerate() {
        let (tr, tc) = (i / across, i % across);
        let rows = if l.tiled {
            l.chunk_h
        } else {
            l.chunk_h.min(l.height - tr * l.chunk_h)
        };
        let data = usize::try_from(off)
            .ok()
            .zip(usize::try_from(len).ok())
            .and_then(|(o, c)| file.get(o..o.checked_add(c)?))
            .ok_or_else(|| format!("chunk {i} lies outside the file"))?;
        let chunk_row = l.chunk_w * n;
        decode(data, chunk_row * rows, &mut raw).map_err(|e| format!("chunk {i}: {e}"))?;
        let x0 = tc * l.chunk_w;
        let cols = l.chunk_w.min(l.width - x0);
        for r in 0..rows {
            let y = tr * l.chunk_h + r;
            if y >= l.height {
                break;
            }
            unpredict_row(
                &mut raw[r * chunk_row..(r + 1) * chunk_row],
                l.chunk_w,
                l,
                &mut samples,
            );
            let dst = y * row_bytes + x0 * n;
            image[dst..dst + cols * n].copy_from_slice(&samples[..cols * n]);
        }
    }
    Ok(image)
}

/// A valid TIFF LZW stream of `data` made of literal codes only (with a
/// clear code every 250 codes so the width stays 9 bits), for tests.
#[cfg(test)]
pub(super) fn encode_literal(data: &[u8]) -> Vec<u8> {
    let mut codes = vec![CLEAR];
    for (i, &b) in data.iter().enumerate() {
        if i > 0 && i % 250 == 0 {
            codes.push(CLEAR);
        }
        codes.push(u16::from(b));
    }
    codes.push(EOI);
    let mut out = Vec::new();
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in codes {
        acc = (acc << 9) | u32::from(c);
        bits += 9;
        while bits >= 8 {
            out.push((acc >> (bits - 8)) as u8);
            bits -= 8;
        }
    }
    if bits > 0 {
        out.push((acc << (8 - bits)) as u8);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Codes packed MSB first with the TIFF early-change widths.
    fn pack(codes: &[(u16, u32)]) -> Vec<u8> {
        let mut out = Vec::new();
        let (mut acc, mut bits) = (0u64, 0u32);
        for &(c, w) in codes {
            acc = (acc << w) | u64::from(c);
            bits += w;
            while bits >= 8 {
                out.push((acc >> (bits - 8)) as u8);
                bits -= 8;
            }
        }
        if bits > 0 {
            out.push((acc << (8 - bits)) as u8);
        }
        out
    }

    #[test]
    fn decodes_table_codes_and_kwkwk() {
        // "ababababa": a b 258(ab) 260(aba, KwKwK) 259(ba)...
        let s = pack(&[
            (256, 9),
            (97, 9),
            (98, 9),
            (258, 9),
            (260, 9),
            (259, 9),
            (257, 9),
        ]);
        let mut out = Vec::new();
        decode(&s, 9, &mut out).unwrap();
        assert_eq!(
            out,
            b"abababab"[..]
                .iter()
                .chain(b"a")
                .copied()
                .collect::<Vec<_>>()
        );
        // Stops at `want` without an end code (libtiff behaviour)...
        let s = pack(&[(256, 9), (97, 9), (98, 9), (258, 9)]);
        decode(&s, 3, &mut out).unwrap();
        assert_eq!(out, b"aba");
        // ...but too little data is an error, as are bad codes.
        assert!(decode(&s, 10, &mut out)
            .unwrap_err()
            .contains("ends after 4"));
        let bad = pack(&[(256, 9), (97, 9), (300, 9)]);
        assert!(decode(&bad, 10, &mut out)
            .unwrap_err()
            .contains("invalid LZW code 300"));
        let bad = pack(&[(256, 9), (258, 9)]);
        assert!(decode(&bad, 10, &mut out)
            .unwrap_err()
            .contains("after a clear"));
        assert!(decode(&[], 1, &mut out).is_err());
        assert!(decode(&[], 0, &mut out).is_ok());
    }

    #[test]
    fn widens_early_and_survives_a_full_table() {
        // 5000 literals without clear codes: the width must grow one code
        // early (10 bits once 511 codes exist, ...) up to 12 bits, and the
        // table stops growing at 4096 codes.
        let data: Vec<u8> = (0..5000u32).map(|i| (i * 7 % 251) as u8).collect();
        let mut codes = vec![(256u16, 9u32)];
        let mut width = 9;
        let mut table_len = 258usize;
        for (i, &b) in data.iter().enumerate() {
            codes.push((u16::from(b), width));
            if i > 0 && table_len < 4096 {
                table_len += 1;
            }
            if table_len + 1 >= (1 << width) && width < 12 {
                width += 1;
            }
        }
        codes.push((257, width));
        let mut out = Vec::new();
        decode(&pack(&codes), data.len(), &mut out).unwrap();
        assert_eq!(out, data);
        // The literal encoder round-trips too.
        decode(&encode_literal(&data), data.len(), &mut out).unwrap();
        assert_eq!(out, data);
    }

    fn layout(
        width: usize,
        height: usize,
        chunk: (usize, usize),
        tiled: bool,
        n: usize,
        predictor: u16,
    ) -> Layout {
        Layout {
            width,
            height,
            chunk_w: chunk.0,
            chunk_h: chunk.1,
            tiled,
            sample_bytes: n,
            big_endian: false,
            predictor,
            offsets: Vec::new(),
            counts: Vec::new(),
        }
    }

    /// Chunks (raw bytes) into a "file" and the layout's offsets.
    fn place(l: &mut Layout, chunks: &[Vec<u8>]) -> Vec<u8> {
        let mut file = vec![0u8; 8];
        for c in chunks {
            let z = encode_literal(c);
            l.offsets.push(file.len() as u64);
            l.counts.push(z.len() as u64);
            file.extend(z);
        }
        file
    }

    #[test]
    fn tiles_strips_and_predictors() {
        let value = |x: usize, y: usize| (x * 13 + y * 1000) as f32 + 0.25;
        let (w, h) = (37usize, 21usize);
        let want: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| value(x, y).to_ne_bytes()))
            .collect();
        // Tiles 16 x 16, no predictor, big-endian samples.
        let mut l = layout(w, h, (16, 16), true, 4, 1);
        l.big_endian = true;
        let mut chunks = Vec::new();
        for ty in 0..2 {
            for tx in 0..3 {
                let mut c = Vec::new();
                for y in ty * 16..ty * 16 + 16 {
                    for x in tx * 16..tx * 16 + 16 {
                        c.extend(value(x, y).to_be_bytes()); // padding reads past the image: any value
                    }
                }
                chunks.push(c);
            }
        }
        let file = place(&mut l, &chunks);
        assert_eq!(decode_image(&file, &l).unwrap(), want);
        // Strips of 8 rows (the last one short), floating-point predictor.
        let mut l = layout(w, h, (w, 8), false, 4, 3);
        let mut chunks = Vec::new();
        for s in 0..3 {
            let mut c = Vec::new();
            for y in s * 8..(s * 8 + 8).min(h) {
                let mut planes = vec![0u8; w * 4];
                for x in 0..w {
                    for (k, b) in value(x, y).to_be_bytes().iter().enumerate() {
                        planes[k * w + x] = *b;
                    }
                }
                for i in (1..planes.len()).rev() {
                    planes[i] = planes[i].wrapping_sub(planes[i - 1]);
                }
                c.extend(planes);
            }
            chunks.push(c);
        }
        let file = place(&mut l, &chunks);
        assert_eq!(decode_image(&file, &l).unwrap(), want);
        // Horizontal predictor on i16 samples.
        let v16 = |x: usize, y: usize| (x as i16 * 300 - y as i16 * 7 - 2000).to_ne_bytes();
        let want16: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).flat_map(move |x| v16(x, y)))
            .collect();
        let mut l = layout(w, h, (w, h), false, 2, 2);
        let mut c = Vec::new();
        for y in 0..h {
            let mut prev = 0i16;
            for x in 0..w {
                let v = i16::from_ne_bytes(v16(x, y));
                c.extend(v.wrapping_sub(prev).to_le_bytes());
                prev = v;
            }
        }
        let file = place(&mut l, &[c]);
        assert_eq!(decode_image(&file, &l).unwrap(), want16);
        // Broken layouts are errors.
        let mut bad = layout(w, h, (w, h), false, 2, 2);
        assert!(decode_image(&file, &bad).is_err()); // no chunks
        bad.offsets = vec![u64::MAX];
        bad.counts = vec![10];
        assert!(decode_image(&file, &bad)
            .unwrap_err()
            .contains("outside the file"));
        bad.offsets = vec![8];
        bad.counts = vec![3];
        assert!(decode_image(&file, &bad)
            .unwrap_err()
            .contains("ends after"));
        bad.predictor = 7;
        assert!(decode_image(&file, &bad).is_err());
    }
}
