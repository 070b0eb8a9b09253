//! Blosc 1.x buffers (the container of format version 2 that c-blosc 1.x writes and OpenVDB
//! stores its Blosc-compressed leaves in), in Rust so that the reader builds for every target,
//! the browser's included: decoding of LZ4 (and LZ4HC) and zlib streams, byte shuffle and plain
//! copies; encoding as OpenVDB does (LZ4, byte shuffle, one block). Other codecs (BloscLZ,
//! Snappy, Zstd) and the bit shuffle, which OpenVDB never writes, are errors naming them.
//!
//! Layout: a 16-byte header (version, codec version, flags, type size, then little-endian u32
//! uncompressed size, block size and total size), then for a compressed buffer one u32 offset
//! per block, each block being one stream, or one per byte of the type ("splits") when the
//! type is at most 16 bytes, the block holds at least 128 values, it is not the short last
//! block and flag 0x10 does not forbid it; each stream is a u32 size and its bytes, stored raw
//! when the size is the stream's uncompressed size.

/// Header bytes.
const HEADER: usize = 16;
const FLAG_SHUFFLE: u8 = 0x01;
const FLAG_MEMCPYED: u8 = 0x02;
const FLAG_BITSHUFFLE: u8 = 0x04;
const FLAG_DONT_SPLIT: u8 = 0x10;
const CODEC_LZ4: u8 = 1;
const CODEC_ZLIB: u8 = 3;
const MAX_SPLITS: usize = 16;
const MIN_SPLIT_VALUES: usize = 128;

fn u32_at(src: &[u8], at: usize) -> Result<usize, String> {
    src.get(at..at + 4)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
        .ok_or_else(|| "corrupt Blosc block (truncated)".to_string())
}

fn splits(typesize: usize, block: usize, last_short: bool, flags: u8) -> usize {
    let split = flags & FLAG_DONT_SPLIT == 0
        && typesize <= MAX_SPLITS
        && block / typesize >= MIN_SPLIT_VALUES
        && !last_short;
    if split { typesize } else { 1 }
}

/// The `nbytes` bytes a Blosc buffer holds; an error naming the problem for a corrupt or
/// truncated buffer, another size, or a codec this decoder does not read.
pub(super) fn decompress(src: &[u8], nbytes: usize) -> Result<Vec<u8>, String> {
    if src.len() < HEADER {
        return Err("corrupt Blosc block (shorter than its header)".into());
    }
    let (version, flags, typesize) = (src[0], src[2], src[3] as usize);
    let (size, block, total) = (u32_at(src, 4)?, u32_at(src, 8)?, u32_at(src, 12)?);
    if version != 2 {
        return Err(format!(
            "a Blosc block of format version {version} (c-blosc 1.x writes 2)"
        ));
    }
    if size != nbytes {
        return Err(format!(
            "a Blosc block holds {size} bytes where {nbytes} are expected"
        ));
    }
    if total != src.len() {
        return Err(format!(
            "corrupt Blosc block (it says {total} bytes, the file has {})",
            src.len()
        ));
    }
    if size == 0 {
        return Ok(Vec::new());
    }
    if block == 0 || typesize == 0 {
        return Err("corrupt Blosc block (zero block or type size)".into());
    }
    if flags & FLAG_MEMCPYED != 0 {
        return src
            .get(HEADER..HEADER + size)
            .filter(|_| total == size + HEADER)
            .map(<[u8]>::to_vec)
            .ok_or_else(|| "corrupt Blosc block (a plain copy of the wrong size)".into());
    }
    if flags & FLAG_BITSHUFFLE != 0 {
        return Err("a Blosc block with the bit shuffle (OpenVDB writes the byte shuffle); re-save the file with OpenVDB".into());
    }
    let codec = flags >> 5;
    if codec != CODEC_LZ4 && codec != CODEC_ZLIB {
        let name = ["BloscLZ", "LZ4", "Snappy", "zlib", "Zstd"]
            .get(codec as usize)
            .map_or_else(|| format!("codec {codec}"), |n| n.to_string());
        return Err(format!(
            "a Blosc block compressed with {name}; this reader takes LZ4 (what OpenVDB writes) and zlib"
        ));
    }
    let blocks = size.div_ceil(block);
    let shuffle = flags & FLAG_SHUFFLE != 0 && typesize > 1;
    let mut out = vec![0u8; size];
    let mut shuffled = vec![0u8; if shuffle { block } else { 0 }];
    for (b, dest) in out.chunks_mut(block).enumerate() {
        let mut at = u32_at(src, HEADER + 4 * b)?;
        let len = dest.len();
        let n = splits(
            typesize,
            len,
            b + 1 == blocks && !size.is_multiple_of(block),
            flags,
        );
        let target: &mut [u8] = if shuffle { &mut shuffled[..len] } else { dest };
        for part in target.chunks_mut(len / n) {
            let csize = u32_at(src, at)?;
            let stream = src
                .get(at + 4..at + 4 + csize)
                .ok_or("corrupt Blosc block (a stream runs past its end)")?;
            at += 4 + csize;
            if csize == part.len() {
                part.copy_from_slice(stream);
            } else if codec == CODEC_LZ4 {
                let got = lz4_flex::block::decompress_into(stream, part)
                    .map_err(|e| format!("corrupt Blosc block (LZ4: {e})"))?;
                if got != part.len() {
                    return Err("corrupt Blosc block (an LZ4 stream of the wrong size)".into());
                }
            } else {
                let mut z = flate2::Decompress::new(true);
                z.decompress(stream, part, flate2::FlushDecompress::Finish)
                    .map_err(|e| format!("corrupt Blosc block (zlib: {e})"))?;
                if z.total_out() as usize != part.len() {
                    return Err("corrupt Blosc block (a zlib stream of the wrong size)".into());
                }
            }
        }
        if shuffle {
            unshuffle(typesize, &shuffled[..len], dest);
        }
    }
    Ok(out)
}

/// Byte planes back to values: `src` holds byte j of every value before byte j + 1; the bytes
/// past the last whole value are as they were.
fn unshuffle(typesize: usize, src: &[u8], dest: &mut [u8]) {
    let values = src.len() / typesize;
    for (i, value) in dest.chunks_exact_mut(typesize).enumerate() {
        for (j, byte) in value.iter_mut().enumerate() {
            *byte = src[j * values + i];
        }
    }
    let whole = values * typesize;
    dest[whole..].copy_from_slice(&src[whole..]);
}

/// Values to byte planes (the inverse of [`unshuffle`]).
fn shuffle(typesize: usize, src: &[u8]) -> Vec<u8> {
    let values = src.len() / typesize;
    let mut out = vec![0u8; src.len()];
    for (i, value) in src.chunks_exact(typesize).enumerate() {
        for (j, byte) in value.iter().enumerate() {
            out[j * values + i] = *byte;
        }
    }
    let whole = values * typesize;
    out[whole..].copy_from_slice(&src[whole..]);
    out
}

/// `raw` as a Blosc buffer of LZ4 streams over its byte shuffle, as OpenVDB writes it (LZ4,
/// byte shuffle, one block; a short second block for the bytes past the last whole value),
/// split per byte of the type where every Blosc reader expects it (the c-blosc 1.x versions
/// from before the split flag included).
pub(super) fn compress(raw: &[u8], typesize: usize) -> Vec<u8> {
    let typesize = typesize.clamp(1, 255);
    let whole = raw.len() - raw.len() % typesize;
    let block = if whole > 0 { whole } else { raw.len().max(1) };
    let blocks: Vec<&[u8]> = raw.chunks(block).collect();
    let mut offsets = Vec::new();
    let mut body = Vec::with_capacity(raw.len() + 64);
    let first = HEADER + 4 * blocks.len();
    for (b, data) in blocks.iter().enumerate() {
        offsets.push(first + body.len());
        let last_short = b + 1 == blocks.len() && !raw.len().is_multiple_of(block);
        let n = splits(typesize, data.len(), last_short, 0);
        let planes = shuffle(typesize, data);
        for part in planes.chunks(data.len() / n) {
            let packed = lz4_flex::block::compress(part);
            let stream = if packed.len() < part.len() {
                &packed[..]
            } else {
                part
            };
            body.extend_from_slice(&(stream.len() as u32).to_le_bytes());
            body.extend_from_slice(stream);
        }
    }
    let flags = FLAG_SHUFFLE | (CODEC_LZ4 << 5);
    let mut out = Vec::with_capacity(first + body.len());
    out.extend_from_slice(&[2, 1, flags, typesize as u8]);
    for v in [raw.len(), block, first + body.len()]
        .into_iter()
        .chain(offsets)
    {
        out.extend_from_slice(&(v as u32).to_le_bytes());
    }
    out.extend_from_slice(&body);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inputs of `tests/fixtures/blosc/*.blosc`, written by c-blosc 1.21.6 from these bytes
    /// (`tests/fixtures/blosc/generate.rs`).
    fn fixture_input(n: usize, typesize: usize) -> Vec<u8> {
        let mut s: u32 = 12345;
        (0..n)
            .map(|i| {
                s = s.wrapping_mul(1664525).wrapping_add(1013904223);
                let (lane, value) = (i % typesize, i / typesize);
                if lane + 1 == typesize {
                    (value / 37) as u8
                } else if s >> 29 == 0 {
                    (s >> 8) as u8
                } else {
                    (value % 5) as u8
                }
            })
            .collect()
    }

    fn fixture_noise(n: usize) -> Vec<u8> {
        let mut s: u64 = 99;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 56) as u8
            })
            .collect()
    }

    fn fixture(name: &str) -> Vec<u8> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/fixtures/blosc")
            .join(format!("{name}.blosc"));
        std::fs::read(path).unwrap()
    }

    #[test]
    fn reads_what_c_blosc_wrote() {
        for (name, typesize, n) in [
            ("lz4_t4_one_block", 4, 2048),
            ("lz4_t4_blocks_leftover", 4, 70012),
            ("lz4hc_t2", 2, 5000),
            ("zlib_t4", 4, 9000),
            ("lz4_t8_noshuffle", 8, 3000),
            ("lz4_t1", 1, 1000),
        ] {
            let got = decompress(&fixture(name), n).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(got == fixture_input(n, typesize), "{name}");
        }
        assert_eq!(
            decompress(&fixture("lz4_t4_noise"), 3000).unwrap(),
            fixture_noise(3000)
        );
    }

    #[test]
    fn other_codecs_and_the_bit_shuffle_are_named() {
        for (name, needle) in [
            ("blosclz_t4", "BloscLZ"),
            ("zstd_t4", "Zstd"),
            ("lz4_t4_bitshuffle", "bit shuffle"),
        ] {
            let e = decompress(&fixture(name), 4096).unwrap_err();
            assert!(e.contains(needle), "{name}: {e}");
        }
    }

    #[test]
    fn round_trips_and_compresses() {
        for (typesize, n) in [
            (4, 2048),
            (2, 1024),
            (4, 30),
            (8, 4100),
            (4, 2050),
            (1, 777),
            (4, 3),
            (4, 0),
        ] {
            let raw = fixture_input(n, typesize);
            let packed = compress(&raw, typesize);
            assert_eq!(decompress(&packed, n).unwrap(), raw, "{typesize} {n}");
            if n >= 1024 {
                assert!(packed.len() < raw.len(), "{typesize} {n}: {}", packed.len());
            }
        }
        let noise = fixture_noise(2048);
        assert_eq!(decompress(&compress(&noise, 4), 2048).unwrap(), noise);
    }

    #[test]
    fn corrupt_buffers_are_errors_not_panics() {
        let good = fixture("lz4_t4_blocks_leftover");
        assert!(
            decompress(&good, 70000)
                .unwrap_err()
                .contains("70012 bytes where 70000")
        );
        for cut in (0..good.len()).step_by(211) {
            assert!(decompress(&good[..cut], 70012).is_err(), "cut at {cut}");
        }
        for i in (0..good.len()).step_by(7) {
            let mut b = good.clone();
            b[i] ^= 0x5a;
            let _ = decompress(&b, 70012);
        }
    }
}
