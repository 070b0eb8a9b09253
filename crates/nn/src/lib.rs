//! The MRPNN network of algorithm.md section 5 as data and as a plain-Rust forward pass: its tensor
//! layout (names and shapes, 49,673 parameters), safetensors weights checked against that
//! layout (and the authors' CUDA header read into it), the 192-point stencil of algorithm.md
//! section 3, and the descriptor the network reads.

mod authors;
mod forward;
mod layout;
mod stencil;
mod vectors;
mod weights;

pub use authors::{AUTHORS_LICENCE, header_name, load_cuda_header, parse_cuda_header};
pub use forward::{
    DENSITY_NORMALISER, DESCRIPTOR_WIDTH, Descriptor, FEATURE_WIDTH, FEATURES, Network, decode,
};
pub use layout::{PARAMETER_COUNT, STREAMS, TensorSpec, layout};
pub use stencil::{HIGH_LAYERS, LAYERS, LOW_LAYERS, Layer, POINTS, Stencil};
pub use vectors::{ReferenceVector, reference_vectors};
pub use weights::{SHIPPED_WEIGHTS, Weights, WeightsError, resolve_weights_path};
