//! Showing an image: the tone map into an rgba8 texture ([`tonemap`]).

pub mod tonemap;
