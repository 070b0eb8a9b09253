//! The reference: a volumetric path tracer ([`path_trace`]), the ground truth MRPNN is
//! checked against.

pub mod path_trace;
