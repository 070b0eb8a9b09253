//! How node values are encoded: full or active-mask compressed, zlib or Blosc, float, double
//! or half.

use crate::VolumeError;
use crate::bytes::ByteReader;

pub(super) const COMPRESS_ZIP: u32 = 0x1;
pub(super) const COMPRESS_ACTIVE_MASK: u32 = 0x2;
pub(super) const COMPRESS_BLOSC: u32 = 0x4;

/// How the values of one grid are encoded.
pub(super) struct Codec {
    pub(super) compression: u32,
    pub(super) scalar: usize,
    pub(super) half: bool,
    pub(super) background: f32,
}

impl Codec {
    pub(super) fn read_full(&self, r: &mut ByteReader, what: &str) -> Result<f32, VolumeError> {
        Ok(if self.scalar == 8 {
            r.f64(what)? as f32
        } else {
            r.f32(what)?
        })
    }

    /// `readData`: `count` stored values, possibly zlib or Blosc compressed, possibly half.
    fn read_data(
        &self,
        r: &mut ByteReader,
        count: usize,
        out: &mut [f32],
    ) -> Result<(), VolumeError> {
        let size = if self.half { 2 } else { self.scalar };
        if self.half && count == 0 {
            // OpenVDB's HalfReader returns before reading anything (not even a block size).
            return Ok(());
        }
        let nbytes = count * size;
        let raw: std::borrow::Cow<[u8]> = if self.compression & (COMPRESS_BLOSC | COMPRESS_ZIP) != 0
        {
            let n = r.i64("a compressed block size")?;
            if n <= 0 {
                let n = n.unsigned_abs() as usize;
                if n != nbytes {
                    return Err(r.error(format!(
                        "an uncompressed block holds {n} bytes where {nbytes} are expected"
                    )));
                }
                r.take(n, "an uncompressed block")?.into()
            } else {
                let src = r.take(n as usize, "a compressed block")?;
                if self.compression & COMPRESS_BLOSC != 0 {
                    super::blosc::decompress(src, nbytes)
                        .map_err(|p| r.error(p))?
                        .into()
                } else {
                    zlib_decompress(src, nbytes).map_err(|p| r.error(p))?.into()
                }
            }
        } else {
            r.take(nbytes, "a value block")?.into()
        };
        for (i, v) in out[..count].iter_mut().enumerate() {
            let b = &raw[i * size..(i + 1) * size];
            *v = match size {
                2 => half::f16::from_le_bytes([b[0], b[1]]).to_f32(),
                4 => f32::from_le_bytes(b.try_into().unwrap()),
                _ => f64::from_le_bytes(b.try_into().unwrap()) as f32,
            };
        }
        Ok(())
    }

    /// `readCompressedValues`: the values of one node (`dest.len()` of them) given its value mask.
    pub(super) fn read_compressed_values(
        &self,
        r: &mut ByteReader,
        dest: &mut [f32],
        value_mask: &[u64],
    ) -> Result<(), VolumeError> {
        let metadata = r.u8("a node's compression metadata")?;
        if metadata > 6 {
            return Err(r.error(format!("invalid node compression metadata {metadata}")));
        }
        let background = self.background;
        let mut inactive1 = background;
        let mut inactive0 = if metadata == 0 {
            background
        } else {
            -background
        };
        if matches!(metadata, 2 | 4 | 5) {
            inactive0 = self.read_full(r, "an inactive value")?;
            if metadata == 5 {
                inactive1 = self.read_full(r, "an inactive value")?;
            }
        }
        let words = dest.len() / 64;
        let mut selection = vec![0u64; words];
        if matches!(metadata, 3..=5) {
            read_mask(r, &mut selection)?;
        }
        let mask_compressed = self.compression & COMPRESS_ACTIVE_MASK != 0 && metadata != 6;
        if mask_compressed {
            let active: usize = value_mask.iter().map(|w| w.count_ones() as usize).sum();
            let mut packed = vec![0f32; active];
            self.read_data(r, active, &mut packed)?;
            let mut next = 0;
            for (i, d) in dest.iter_mut().enumerate() {
                if bit(value_mask, i) {
                    *d = packed[next];
                    next += 1;
                } else {
                    *d = if bit(&selection, i) {
                        inactive1
                    } else {
                        inactive0
                    };
                }
            }
        } else {
            let n = dest.len();
            self.read_data(r, n, dest)?;
        }
        Ok(())
    }
}

pub(super) fn bit(mask: &[u64], i: usize) -> bool {
    mask[i >> 6] >> (i & 63) & 1 == 1
}

pub(super) fn read_mask(r: &mut ByteReader, out: &mut [u64]) -> Result<(), VolumeError> {
    let b = r.take(out.len() * 8, "a node mask")?;
    for (w, c) in out.iter_mut().zip(b.chunks_exact(8)) {
        *w = u64::from_le_bytes(c.try_into().unwrap());
    }
    Ok(())
}

fn zlib_decompress(src: &[u8], nbytes: usize) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut out = Vec::with_capacity(nbytes);
    flate2::read::ZlibDecoder::new(src)
        .take(nbytes as u64 + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("corrupt zlib block: {e}"))?;
    if out.len() != nbytes {
        return Err(format!(
            "a zlib block holds {} bytes where {nbytes} are expected",
            out.len()
        ));
    }
    Ok(out)
}
