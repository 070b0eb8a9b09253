//! Training data for the network (algorithm.md section 7): points from delta-tracking walks of camera
//! rays, parameters drawn over documented ranges, descriptors from the render kernel's point
//! mode, labels from GPU random walks with per-order sums, written as safetensors shards with a
//! manifest.
//!
//! The work is cut into units, one per (volume, group); a group is one light direction and
//! density scale (one transmittance rebuild) and `g_per_group` phase asymmetries (one phase LUT
//! each) of `points_per_g` points. Each unit is one shard file, written atomically and named
//! after the unit, so a run can be resumed (finished units are skipped), split with
//! `shard = (k, n)` (unit i belongs to shard i % n) and merged by putting the files in one
//! directory: the manifest lists whatever finished units the directory holds. Every random
//! choice comes from the seed and the unit's indices, so a unit's content does not depend on
//! which shard or run made it (on a given adapter).

mod config;
mod generator;
mod labels;
mod sampling;
mod shards;
pub mod volumes;

pub use config::{
    CENTRAL_TARGET, DatasetConfig, MAX_PATH_VERTICES, PATH_VERTEX_G, PATH_VERTEX_SPACING, Ranges,
    Unit, units,
};
pub use generator::{Generator, VIEW_STRATA, ViewCell};
pub use labels::UnitReport;
pub use sampling::group_parameters;
pub use shards::{
    Manifest, ShardEntry, config_fingerprint, read_shard_entry, unit_done, write_manifest,
    write_shard,
};
use std::path::PathBuf;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum DatagenError {
    /// A GPU pass failed.
    #[error(transparent)]
    Render(#[from] mrpnn_render::RenderError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A setting or an existing file is inconsistent; the message says which.
    #[error("{0}")]
    Invalid(String),
}
