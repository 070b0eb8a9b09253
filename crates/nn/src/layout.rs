//! Tensor names and shapes (`[out, in]`, PyTorch layout) of algorithm.md section 5.

use crate::stencil::{HIGH_LAYERS, LOW_LAYERS, Stencil};

/// One tensor of the network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TensorSpec {
    /// Canonical name, e.g. `low.density.block0.weight`.
    pub name: String,
    /// Rows (outputs).
    pub rows: usize,
    /// Columns (inputs); 1 for a bias.
    pub cols: usize,
    /// Whether it is a bias vector (stored with shape `[rows]`).
    pub bias: bool,
}

impl TensorSpec {
    /// The safetensors shape.
    pub fn shape(&self) -> Vec<usize> {
        if self.bias {
            vec![self.rows]
        } else {
            vec![self.rows, self.cols]
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }

    /// Whether it holds no values (never, for the network's tensors).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The three feature streams, in the order of the descriptor and the concatenation.
pub const STREAMS: [&str; 3] = ["density", "transmittance", "phase"];

/// Total parameters.
pub const PARAMETER_COUNT: usize = 49_673;

fn dense(out: &mut Vec<TensorSpec>, name: &str, rows: usize, cols: usize, bias: bool) {
    out.push(TensorSpec {
        name: format!("{name}.weight"),
        rows,
        cols,
        bias: false,
    });
    if bias {
        out.push(TensorSpec {
            name: format!("{name}.bias"),
            rows,
            cols: 1,
            bias: true,
        });
    }
}

/// Every tensor, in a fixed order (the GPU buffer's order).
pub fn layout() -> Vec<TensorSpec> {
    let mut t = Vec::new();
    for k in 0..LOW_LAYERS {
        dense(&mut t, &format!("low.se{k}.fc1"), 8, 8, false);
        dense(&mut t, &format!("low.se{k}.fc2"), 3, 8, false);
    }
    for k in 0..HIGH_LAYERS {
        dense(&mut t, &format!("high.se{k}.fc1"), 8, 8, false);
        dense(&mut t, &format!("high.se{k}.fc2"), 3, 8, false);
    }
    // Block k of the low branch is as wide as stencil layer k (the concatenations keep the
    // running width equal to the next layer's size); the output block keeps the last width.
    // The high branch is as wide as its layers.
    let stencil = Stencil::mrpnn();
    let size = |k: usize| stencil.layers[k].len();
    let low_widths: Vec<usize> = (0..LOW_LAYERS).chain([LOW_LAYERS - 1]).map(size).collect();
    for s in STREAMS {
        for (k, w) in low_widths.iter().enumerate() {
            dense(&mut t, &format!("low.{s}.block{k}"), *w, *w, true);
        }
    }
    let high_width = size(LOW_LAYERS);
    for s in STREAMS {
        for k in 0..=HIGH_LAYERS {
            dense(
                &mut t,
                &format!("high.{s}.block{k}"),
                high_width,
                high_width,
                true,
            );
        }
    }
    dense(&mut t, "albedo.embed", 8, 3, true);
    dense(&mut t, "albedo.se.fc1", 16, 75, false);
    dense(&mut t, "albedo.se.fc2", 6, 16, false);
    for (k, (o, i)) in [(128, 128), (64, 128), (32, 64), (16, 32)]
        .iter()
        .enumerate()
    {
        dense(&mut t, &format!("albedo.reduce{k}"), *o, *i, true);
    }
    for b in 0..6 {
        dense(&mut t, &format!("albedo.res{b}.fca"), 16, 16, true);
        dense(&mut t, &format!("albedo.res{b}.fcb"), 16, 16, true);
    }
    dense(&mut t, "albedo.output", 1, 16, true);
    t
}

#[cfg(test)]
mod tests {
    #[test]
    fn layout_has_the_authors_parameter_count() {
        let t = super::layout();
        assert_eq!(t.len(), 146);
        assert_eq!(
            t.iter().map(|s| s.len()).sum::<usize>(),
            super::PARAMETER_COUNT
        );
    }
}
