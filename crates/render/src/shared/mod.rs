//! What several kernels bind: the camera and the image ([`camera`]), the medium ([`medium`]),
//! the lights ([`lights`], with the sky's directions for MRPNN in [`sky_directions`]) and the
//! Monte Carlo passes' work counters ([`counters`]), and whether the adapter filters textures
//! exactly ([`filter_probe`]).

pub mod camera;
pub mod counters;
pub mod filter_probe;
pub mod lights;
pub mod medium;
pub mod sky_directions;
