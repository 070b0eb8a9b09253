//! The files a data set is made of: shards written atomically, each with its config's
//! fingerprint, and the manifest that lists the finished ones.

use crate::DatagenError;
use crate::config::{DatasetConfig, Unit};
use std::collections::HashMap;
use std::path::Path;

/// The config as canonical JSON: units made with different settings never mix.
pub fn config_fingerprint(config: &DatasetConfig) -> String {
    serde_json::to_string(config).expect("serialises")
}

pub(crate) fn write_tensors(
    tensors: &[(&str, Vec<usize>, &[f32])],
    meta: HashMap<String, String>,
) -> Vec<u8> {
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(name, shape, data)| {
            (
                name.to_string(),
                safetensors::tensor::TensorView::new(
                    safetensors::Dtype::F32,
                    shape.clone(),
                    bytemuck::cast_slice(data),
                )
                .expect("shape matches data"),
            )
        })
        .collect();
    safetensors::serialize(views, Some(meta)).expect("serialises")
}

/// One finished shard as the manifest lists it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShardEntry {
    /// File name, relative to the manifest.
    pub file: String,
    /// Volume name.
    pub volume: String,
    /// train or validation.
    pub split: String,
    /// Points in the shard.
    pub points: usize,
    /// Light direction of the group.
    pub light: String,
    /// Density scale of the group.
    pub density_scale: f32,
}

/// The data set's index: its settings and every finished shard in the directory.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Format version.
    pub version: u32,
    /// The settings all shards were made with.
    pub config: DatasetConfig,
    /// Total points.
    pub points: usize,
    /// The shards, sorted by file name.
    pub shards: Vec<ShardEntry>,
}

/// Reads a shard's metadata and point count; `None` if the file is not a complete shard.
pub fn read_shard_entry(path: &Path) -> Option<(ShardEntry, String)> {
    let bytes = std::fs::read(path).ok()?;
    let st = safetensors::SafeTensors::deserialize(&bytes).ok()?;
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).ok()?;
    let meta = meta.metadata().clone()?;
    let points = st.tensor("label_mean").ok()?.shape()[0];
    let entry = ShardEntry {
        file: path.file_name()?.to_string_lossy().into_owned(),
        volume: meta.get("volume")?.clone(),
        split: meta.get("split")?.clone(),
        points,
        light: meta.get("light")?.clone(),
        density_scale: meta.get("density_scale")?.parse().ok()?,
    };
    Some((entry, meta.get("config")?.clone()))
}

/// Scans `dir` for finished shards of `config` and writes `manifest.json`; refuses shards made
/// with other settings.
pub fn write_manifest(dir: &Path, config: &DatasetConfig) -> Result<Manifest, DatagenError> {
    let io = |source| DatagenError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let want = config_fingerprint(config);
    let mut shards = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let path = e.map_err(io)?.path();
        if path.extension().and_then(|s| s.to_str()) != Some("safetensors") {
            continue;
        }
        match read_shard_entry(&path) {
            Some((entry, fp)) if fp == want => shards.push(entry),
            Some(_) => {
                return Err(DatagenError::Invalid(format!(
                    "{} was made with other settings than this run's; use another output \
                     directory or the same settings",
                    path.display()
                )));
            }
            None => {}
        }
    }
    shards.sort_by(|a, b| a.file.cmp(&b.file));
    let manifest = Manifest {
        version: 1,
        config: config.clone(),
        points: shards.iter().map(|s| s.points).sum(),
        shards,
    };
    let path = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).expect("serialises");
    std::fs::write(&path, text).map_err(|source| DatagenError::Io { path, source })?;
    Ok(manifest)
}

/// Whether `dir/unit` already holds a finished shard of `config` (resuming skips it).
pub fn unit_done(dir: &Path, config: &DatasetConfig, unit: Unit) -> Result<bool, DatagenError> {
    let path = dir.join(unit.file_name(config));
    if !path.exists() {
        return Ok(false);
    }
    match read_shard_entry(&path) {
        Some((_, fp)) if fp == config_fingerprint(config) => Ok(true),
        Some(_) => Err(DatagenError::Invalid(format!(
            "{} was made with other settings than this run's; use another output directory or \
             the same settings",
            path.display()
        ))),
        // An unreadable file is not ours to delete: say so.
        None => Err(DatagenError::Invalid(format!(
            "{} exists but is not a complete shard; remove it to regenerate that unit",
            path.display()
        ))),
    }
}

/// Writes a shard atomically (temporary file, then rename).
pub fn write_shard(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), DatagenError> {
    let tmp = dir.join(format!(".{name}.partial"));
    let path = dir.join(name);
    std::fs::write(&tmp, bytes).map_err(|source| DatagenError::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, &path).map_err(|source| DatagenError::Io { path, source })
}
