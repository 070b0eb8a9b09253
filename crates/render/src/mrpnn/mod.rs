//! The MRPNN renderer of algorithm.md section 6: its kernels and the frame ([`frame`]: read
//! `NeuralKernel::record_band` there first), the queue of collisions the network sees
//! ([`queue`], with the record layout passes hand each other in [`layout`]), the descriptor
//! gather ([`descriptor`], reading the stencil and features of [`stencil`]; CPU twin
//! [`descriptor_twin`]), the network ([`network`]) and point
//! mode ([`points`]). Stateless: a render takes a [`crate::GpuScene`] and the
//! [`network::NetworkWeights`].

pub mod descriptor;
pub mod descriptor_twin;
pub mod frame;
pub mod layout;
pub mod network;
pub mod points;
pub mod queue;
pub mod stencil;
