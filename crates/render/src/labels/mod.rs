//! The training labels of algorithm.md section 7: random walks with per-order sums, and where
//! gen-data puts its points ([`label_walks`]).

pub mod label_walks;
