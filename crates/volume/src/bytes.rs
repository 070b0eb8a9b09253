//! A bounds-checked little-endian reader over a file's bytes: every read past the end becomes
//! a "truncated" error naming the file, the offset and what was being read.

use crate::VolumeError;
use std::path::Path;

pub(crate) struct ByteReader<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> ByteReader<'a> {
    pub fn new(path: &'a Path, bytes: &'a [u8]) -> Self {
        ByteReader {
            path,
            bytes,
            pos: 0,
        }
    }

    pub fn pos(&self) -> usize {
        self.pos
    }

    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    pub fn seek(&mut self, pos: u64, what: &str) -> Result<(), VolumeError> {
        if pos > self.bytes.len() as u64 {
            return Err(self.error(format!(
                "{what} points to byte {pos}, past the end of the file ({} bytes)",
                self.bytes.len()
            )));
        }
        self.pos = pos as usize;
        Ok(())
    }

    pub fn error(&self, problem: impl Into<String>) -> VolumeError {
        VolumeError::format(self.path, problem)
    }

    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], VolumeError> {
        if n > self.remaining() {
            return Err(self.error(format!(
                "truncated: {what} needs {n} bytes at offset {}, only {} left",
                self.pos,
                self.remaining()
            )));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], VolumeError> {
        Ok(self
            .take(N, what)?
            .try_into()
            .expect("take returned N bytes"))
    }

    pub fn u8(&mut self, what: &str) -> Result<u8, VolumeError> {
        Ok(self.array::<1>(what)?[0])
    }
    pub fn i32(&mut self, what: &str) -> Result<i32, VolumeError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }
    pub fn u32(&mut self, what: &str) -> Result<u32, VolumeError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    pub fn i64(&mut self, what: &str) -> Result<i64, VolumeError> {
        Ok(i64::from_le_bytes(self.array(what)?))
    }
    pub fn f32(&mut self, what: &str) -> Result<f32, VolumeError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }
    pub fn f64(&mut self, what: &str) -> Result<f64, VolumeError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// `n` little-endian f32 values.
    pub fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>, VolumeError> {
        let bytes = self.take(
            n.checked_mul(4)
                .ok_or_else(|| self.error(format!("{what}: size overflows")))?,
            what,
        )?;
        Ok(f32s_from_le(bytes))
    }
}

/// Decodes little-endian f32 values (length must be a multiple of 4).
pub(crate) fn f32s_from_le(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// Reads a whole file, naming it on failure.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, VolumeError> {
    std::fs::read(path).map_err(|e| VolumeError::io(path, e))
}

/// Writes a file through a temporary sibling and a rename, so a failed write never leaves a
/// half-written file under the final name.
pub(crate) fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), VolumeError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| VolumeError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| VolumeError::io(path, e))
}
