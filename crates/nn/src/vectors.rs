//! Reference vectors (`network-vectors.json`): descriptors with the decoded `S_ms` a network is
//! expected to give for them, the format in which the authors' outputs are kept for tests.

use crate::Descriptor;
use serde::Deserialize;

/// One descriptor, a grey albedo and the expected decoded output.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceVector {
    /// The descriptor.
    pub descriptor: Descriptor,
    /// The albedo of every channel.
    pub albedo: f32,
    /// The expected S_ms (computed in float64).
    pub s_ms: f64,
}

#[derive(Deserialize)]
struct RawVector {
    density: Vec<f32>,
    transmittance: Vec<f32>,
    phase: Vec<f32>,
    g: f32,
    gamma: f32,
    albedo: f32,
    s_ms: f64,
}

#[derive(Deserialize)]
struct RawFile {
    vectors: Vec<RawVector>,
}

/// Parses a `network-vectors.json` text.
pub fn reference_vectors(json: &str) -> Result<Vec<ReferenceVector>, String> {
    let raw: RawFile = serde_json::from_str(json).map_err(|e| e.to_string())?;
    Ok(raw
        .vectors
        .into_iter()
        .map(|v| ReferenceVector {
            descriptor: Descriptor {
                density: v.density,
                transmittance: v.transmittance,
                phase: v.phase,
                g: v.g,
                gamma: v.gamma,
            },
            albedo: v.albedo,
            s_ms: v.s_ms,
        })
        .collect())
}
