//! What the MRPNN passes hand each other, written once for the host and (as the generated
//! module `generated/constants`, [`wgsl`]) the shaders: the descriptor record a query's
//! gather writes and the network reads, where records sit in the records texture, and the
//! queue's counters.

use mrpnn_nn::{Descriptor, FEATURES, POINTS};

/// Floats per record: the [`FEATURES`] features (densities, transmittances, phases, each
/// [`POINTS`] long), then g, gamma and the albedo's first channel ([`RECORD_G`],
/// [`RECORD_GAMMA`], [`RECORD_ALBEDO`]), padded to a whole vec4.
pub const RECORD_STRIDE: usize = (FEATURES + 3).div_ceil(4) * 4;
/// Where g is in a record (floats).
pub const RECORD_G: usize = FEATURES;
/// Where gamma is in a record (floats).
pub const RECORD_GAMMA: usize = FEATURES + 1;
/// Where the albedo is in a record (floats).
pub const RECORD_ALBEDO: usize = FEATURES + 2;
/// Texels (`vec4`s) of one record.
pub const RECORD_VEC4S: u32 = (RECORD_STRIDE / 4) as u32;
/// Records per row of the records texture (the row stays within WebGPU's 8192 texels).
pub const RECORDS_PER_ROW: u32 = 8192 / RECORD_VEC4S;

// The scalars fill one texel of their own, right after the features.
const _: () = assert!(FEATURES.is_multiple_of(4) && RECORD_STRIDE == FEATURES + 4);

/// Where texel `i` of record `q` is in the records texture (`record_texel` of the generated
/// constants).
pub fn record_texel(q: u32, i: u32) -> (u32, u32) {
    (
        (q % RECORDS_PER_ROW) * RECORD_VEC4S + i,
        q / RECORDS_PER_ROW,
    )
}

/// Appends a host record of `d` at grey albedo `albedo` to `out`.
pub fn push_record(out: &mut Vec<f32>, d: &Descriptor, albedo: f32) {
    let start = out.len();
    out.extend_from_slice(&d.density);
    out.extend_from_slice(&d.transmittance);
    out.extend_from_slice(&d.phase);
    debug_assert_eq!(out.len() - start, RECORD_G);
    out.extend_from_slice(&[d.g, d.gamma, albedo]);
    out.resize(start + RECORD_STRIDE, 0.0);
}

/// The features of a record, as a descriptor with the given g and gamma.
pub fn record_features(record: &[f32], g: f32, gamma: f32) -> Descriptor {
    Descriptor {
        density: record[..POINTS].to_vec(),
        transmittance: record[POINTS..2 * POINTS].to_vec(),
        phase: record[2 * POINTS..FEATURES].to_vec(),
        g,
        gamma,
    }
}

/// The queue's counters (`array<u32, QUEUE_COUNTERS>` in the shaders).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QueueCounter {
    /// Queries queued in the band being rendered (reset per band).
    Length,
    /// Network evaluations since the render started.
    Evaluations,
}

impl QueueCounter {
    /// Every counter, in index order.
    pub const ALL: [QueueCounter; 2] = [QueueCounter::Length, QueueCounter::Evaluations];

    /// Its index in the counters.
    pub const fn index(self) -> usize {
        self as usize
    }

    fn wgsl_name(self) -> &'static str {
        match self {
            QueueCounter::Length => "QUEUE_LENGTH",
            QueueCounter::Evaluations => "QUEUE_EVALUATIONS",
        }
    }
}

/// Bytes of the queue's counters.
pub const QUEUE_COUNTER_BYTES: u64 = (QueueCounter::ALL.len() * size_of::<u32>()) as u64;

/// The WGSL of this file's constants (part of `generated/constants`).
pub fn wgsl() -> String {
    let counters: String = QueueCounter::ALL
        .iter()
        .map(|c| format!("const {}: u32 = {}u;\n", c.wgsl_name(), c.index()))
        .collect();
    format!(
        "// The descriptor record (crates/render/src/mrpnn/layout.rs): FEATURES features, then\n\
         // the scalars texel (g, gamma, albedo), RECORD_VEC4S texels a record and\n\
         // RECORDS_PER_ROW records a row of the records texture.\n\
         const POINTS: u32 = {POINTS}u;\n\
         const FEATURES: u32 = {FEATURES}u;\n\
         const RECORD_STRIDE: u32 = {RECORD_STRIDE}u;\n\
         const RECORD_VEC4S: u32 = {RECORD_VEC4S}u;\n\
         const RECORDS_PER_ROW: u32 = {RECORDS_PER_ROW}u;\n\
         const RECORD_SCALARS: u32 = {}u;\n\
         fn record_texel(q: u32, i: u32) -> vec2<u32> {{\n\
         \x20   return vec2<u32>((q % RECORDS_PER_ROW) * RECORD_VEC4S + i, q / RECORDS_PER_ROW);\n\
         }}\n\
         struct RecordScalars {{\n\
         \x20   g: f32,\n\
         \x20   gamma: f32,\n\
         \x20   albedo: f32,\n\
         }}\n\
         fn scalars_texel(s: RecordScalars) -> vec4<f32> {{\n\
         \x20   return vec4<f32>(s.g, s.gamma, s.albedo, 0.0f);\n\
         }}\n\
         fn texel_scalars(t: vec4<f32>) -> RecordScalars {{\n\
         \x20   return RecordScalars(t.x, t.y, t.z);\n\
         }}\n\n\
         // The queue's counters (QueueCounter in the same file).\n\
         {counters}const QUEUE_COUNTERS: u32 = {}u;\n",
        RECORD_G / 4,
        QueueCounter::ALL.len()
    )
}
