//! Weights in safetensors files, checked against the layout: every tensor present, f32, of
//! its exact shape, finite; nothing extra.

use crate::layout::{TensorSpec, layout};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a weights file was refused.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file's contents do not match the network.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the tensor.
        problem: String,
    },
}

/// Where the project's trained weights are shipped, relative to the repository root.
pub const SHIPPED_WEIGHTS: &str = "assets/weights/mrpnn.safetensors";

/// The weights file to use: `explicit` if given, else the shipped weights (in the working
/// directory's `assets/`, or in the source tree this crate was built from). The error says
/// how to pass a file.
pub fn resolve_weights_path(explicit: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    let candidates = [
        PathBuf::from(SHIPPED_WEIGHTS),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(SHIPPED_WEIGHTS),
    ];
    candidates.into_iter().find(|p| p.exists()).ok_or_else(|| {
        format!(
            "no weights given and none shipped yet ({SHIPPED_WEIGHTS} is missing: the project's own \
             trained weights are not released yet). Pass a weights file with --weights FILE \
             (a safetensors file in the layout of crates/nn, e.g. the authors' weights converted)"
        )
    })
}

/// All parameters of a network, by canonical tensor name (row-major `[out, in]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    tensors: BTreeMap<String, Vec<f32>>,
}

impl Weights {
    /// Reads and checks a safetensors file.
    pub fn load(path: &Path) -> Result<Weights, WeightsError> {
        let bytes = std::fs::read(path).map_err(|e| WeightsError::Io {
            path: path.into(),
            source: e,
        })?;
        Weights::from_bytes(&bytes).map_err(|problem| WeightsError::Invalid {
            path: path.into(),
            problem,
        })
    }

    /// Parses and checks safetensors bytes; the error names the offending tensor.
    pub fn from_bytes(bytes: &[u8]) -> Result<Weights, String> {
        let st = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| format!("not a valid safetensors file: {e}"))?;
        let specs = layout();
        let mut tensors = BTreeMap::new();
        for spec in &specs {
            let view = st.tensor(&spec.name).map_err(|_| {
                format!("missing tensor {:?} (shape {:?})", spec.name, spec.shape())
            })?;
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(format!(
                    "tensor {:?} is {:?}; f32 is required",
                    spec.name,
                    view.dtype()
                ));
            }
            if view.shape() != spec.shape().as_slice() {
                return Err(format!(
                    "tensor {:?} has shape {:?}; the network needs {:?}",
                    spec.name,
                    view.shape(),
                    spec.shape()
                ));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            tensors.insert(spec.name.clone(), values);
        }
        for name in st.names() {
            tensors.entry(name.to_string()).or_default();
        }
        Weights::from_tensors(tensors)
    }

    /// Checks named tensors against the layout: every tensor present with its length, every
    /// value finite, no other name; the error names the offending tensor.
    pub fn from_tensors(tensors: BTreeMap<String, Vec<f32>>) -> Result<Weights, String> {
        let specs = layout();
        for spec in &specs {
            let values = tensors.get(&spec.name).ok_or_else(|| {
                format!("missing tensor {:?} (shape {:?})", spec.name, spec.shape())
            })?;
            if values.len() != spec.len() {
                return Err(format!(
                    "tensor {:?} has {} values; the network needs {:?}",
                    spec.name,
                    values.len(),
                    spec.shape()
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(format!(
                    "tensor {:?} holds a non-finite value ({}) at index {i}",
                    spec.name, values[i]
                ));
            }
        }
        let mut extra: Vec<&String> = tensors
            .keys()
            .filter(|n| !specs.iter().any(|s| &s.name == *n))
            .collect();
        if !extra.is_empty() {
            extra.sort();
            return Err(format!(
                "unexpected tensors {extra:?} (not part of the network)"
            ));
        }
        Ok(Weights { tensors })
    }

    /// Weights with every value drawn uniformly from [-scale, scale] by a seeded generator (tests).
    pub fn random(seed: u64, scale: f32) -> Weights {
        let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
        };
        let tensors = layout()
            .into_iter()
            .map(|s| (s.name.clone(), (0..s.len()).map(|_| next()).collect()))
            .collect();
        Weights { tensors }
    }

    /// The values of a tensor; panics on a name outside the layout.
    pub fn get(&self, name: &str) -> &[f32] {
        &self.tensors[name]
    }

    /// Serialises to safetensors bytes (the layout's names and shapes).
    pub fn to_bytes(&self) -> Vec<u8> {
        let specs = layout();
        let data: Vec<(String, Vec<u8>, Vec<usize>)> = specs
            .iter()
            .map(|s| {
                (
                    s.name.clone(),
                    self.tensors[&s.name]
                        .iter()
                        .flat_map(|v| v.to_le_bytes())
                        .collect(),
                    s.shape(),
                )
            })
            .collect();
        let views: Vec<(String, safetensors::tensor::TensorView)> = data
            .iter()
            .map(|(n, b, shape)| {
                (
                    n.clone(),
                    safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), b)
                        .expect("consistent"),
                )
            })
            .collect();
        safetensors::serialize(views, None).expect("serialises")
    }

    /// The GPU buffer: each tensor's rows padded to a multiple of 4 values, in layout order,
    /// with the offset of each tensor in vec4 units.
    pub fn gpu_layout(&self) -> (Vec<f32>, Vec<(TensorSpec, u32)>) {
        let mut buf = Vec::new();
        let mut offsets = Vec::new();
        for spec in layout() {
            offsets.push((spec.clone(), (buf.len() / 4) as u32));
            let v = &self.tensors[&spec.name];
            if spec.bias {
                buf.extend_from_slice(v);
                buf.resize(buf.len().div_ceil(4) * 4, 0.0);
            } else {
                let padded = spec.cols.div_ceil(4) * 4;
                for r in 0..spec.rows {
                    buf.extend_from_slice(&v[r * spec.cols..(r + 1) * spec.cols]);
                    buf.resize(buf.len() + padded - spec.cols, 0.0);
                }
            }
        }
        (buf, offsets)
    }
}
