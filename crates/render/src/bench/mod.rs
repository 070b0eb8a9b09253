//! Yardsticks for benchmarks: the adapter's FMA peak ([`fma_peak`]).

pub mod fma_peak;
