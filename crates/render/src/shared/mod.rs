//! What several kernels bind: the camera and the image ([`camera`]), the medium ([`medium`]),
//! the lights ([`lights`], with the sky's directions for MRPNN in [`sky_directions`]) and the
//! Monte Carlo passes' work counters ([`counters`]).

pub mod camera;
pub mod counters;
pub mod lights;
pub mod medium;
pub mod sky_directions;
