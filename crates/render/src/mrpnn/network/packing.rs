//! How the network's weights are laid out for the generated code: packed into
//! [`WEIGHT_BINDINGS`] uniform buffers (or textures) of at most 64 KiB ([`WeightPacking`]);
//! each group of tensors that one piece of generated code reads (the 27 low-frequency blocks,
//! the 12 residual layers, ...) lives in one buffer, in layout order, so that a loop over
//! streams or blocks steps through it at a constant stride. Everything comes from
//! `mrpnn_nn::layout()`: no size is typed here.

use mrpnn_nn::{TensorSpec, Weights};
use std::collections::HashMap;

/// Buffers the weights are packed into (the weights group, bindings 0..).
pub const WEIGHT_BINDINGS: usize = 4;

/// The most `vec4`s of f32 one uniform binding holds (64 KiB, the WebGPU default limit).
pub const BINDING_VEC4S: usize = 4096;

/// Where every tensor lives: binding and offset in `vec4`s, rows padded to whole `vec4`s.
#[derive(Clone, Debug)]
pub struct WeightPacking {
    /// `vec4`s used in each binding.
    pub sizes: [usize; WEIGHT_BINDINGS],
    place: HashMap<String, (usize, usize)>,
}

/// `vec4`s a tensor takes: rows of `ceil(cols / 4)` (a bias: `ceil(rows / 4)`).
pub(crate) fn vec4s(t: &TensorSpec) -> usize {
    if t.bias {
        t.rows.div_ceil(4)
    } else {
        t.rows * t.cols.div_ceil(4)
    }
}

/// The code site (group of tensors one piece of generated code reads) of a tensor.
fn code_site(t: &TensorSpec) -> String {
    if t.bias {
        return "biases".into();
    }
    let n = &t.name;
    for (prefix, site) in [
        ("low.se", "se.fc"),
        ("high.se", "se.fc"),
        ("albedo.res", "albedo.res"),
    ] {
        if n.starts_with(prefix) {
            return if prefix.ends_with(".se") {
                format!("{site}{}", &n[n.len() - 8..n.len() - 7])
            } else {
                site.into()
            };
        }
    }
    if n.starts_with("low.") {
        return "low.blocks".into();
    }
    if n.starts_with("high.") {
        return "high.blocks".into();
    }
    n.trim_end_matches(".weight").to_string()
}

/// The tensors whose f16 rounding residual is packed too (`NAME.lo`, see [`packed_layout`]):
/// the output layer. Its 16 weights sum activations into `yhat` with much cancellation, so
/// rounding them to f16 alone made images 2.3% brighter (model-side, 64^2); as `hi + lo` pairs
/// of f16 they keep about 22 bits.
const SPLIT_IN_F16: [&str; 2] = ["albedo.output.weight", "albedo.output.bias"];

/// crates/nn's layout plus the residual tensors of [`SPLIT_IN_F16`].
fn packed_layout() -> Vec<TensorSpec> {
    let mut layout = mrpnn_nn::layout();
    for name in SPLIT_IN_F16 {
        let t = layout
            .iter()
            .find(|t| t.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .clone();
        layout.push(TensorSpec {
            name: format!("{name}.lo"),
            ..t
        });
    }
    layout
}

impl WeightPacking {
    /// The packing of crates/nn's layout: code sites first-fit by decreasing size.
    pub fn new() -> WeightPacking {
        let layout = packed_layout();
        let mut sites: Vec<(String, Vec<&TensorSpec>)> = Vec::new();
        for t in &layout {
            let s = code_site(t);
            match sites.iter_mut().find(|(n, _)| *n == s) {
                Some((_, v)) => v.push(t),
                None => sites.push((s, vec![t])),
            }
        }
        let size = |v: &Vec<&TensorSpec>| v.iter().map(|t| vec4s(t)).sum::<usize>();
        sites.sort_by_key(|(_, v)| std::cmp::Reverse(size(v)));
        let mut sizes = [0usize; WEIGHT_BINDINGS];
        let mut place = HashMap::new();
        for (name, tensors) in &sites {
            let need = size(tensors);
            let b = (0..WEIGHT_BINDINGS)
                .find(|&b| sizes[b] + need <= BINDING_VEC4S)
                .unwrap_or_else(|| {
                    panic!("the weights do not fit {WEIGHT_BINDINGS} uniform bindings ({name})")
                });
            for t in tensors {
                place.insert(t.name.clone(), (b, sizes[b]));
                sizes[b] += vec4s(t);
            }
        }
        WeightPacking { sizes, place }
    }

    /// Binding and `vec4` offset of tensor `name`.
    pub fn at(&self, name: &str) -> (usize, usize) {
        *self
            .place
            .get(name)
            .unwrap_or_else(|| panic!("tensor {name} is not in the layout"))
    }

    /// `(binding, base, stride)` with tensor `name(k)` at `base + stride * k`, k < count.
    pub(crate) fn affine(
        &self,
        count: usize,
        name: impl Fn(usize) -> String,
    ) -> (usize, usize, usize) {
        let (b, base) = self.at(&name(0));
        let stride = if count > 1 {
            self.at(&name(1)).1 - base
        } else {
            0
        };
        for k in 0..count {
            assert_eq!(
                self.at(&name(k)),
                (b, base + stride * k),
                "{} is not at a constant stride",
                name(k)
            );
        }
        (b, base, stride)
    }

    /// The buffers' contents for `weights`, each padded to at least one `vec4`.
    pub fn pack(&self, weights: &Weights) -> Vec<Vec<[f32; 4]>> {
        let mut out: Vec<Vec<[f32; 4]>> = self
            .sizes
            .iter()
            .map(|&n| vec![[0.0; 4]; n.max(1)])
            .collect();
        for t in packed_layout() {
            let (b, off) = self.at(&t.name);
            let residual: Vec<f32>;
            let v = match t.name.strip_suffix(".lo") {
                Some(base) => {
                    residual = weights
                        .get(base)
                        .iter()
                        .map(|&w| w - half::f16::from_f32(w).to_f32())
                        .collect();
                    &residual[..]
                }
                None => weights.get(&t.name),
            };
            let (rows, cols) = if t.bias {
                (1, t.rows)
            } else {
                (t.rows, t.cols)
            };
            let n4 = cols.div_ceil(4);
            for r in 0..rows {
                for c in 0..cols {
                    out[b][off + r * n4 + c / 4][c % 4] = v[r * cols + c];
                }
            }
        }
        out
    }
}

impl Default for WeightPacking {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_weights_fit_and_every_tensor_is_placed_once() {
        let p = super::WeightPacking::new();
        assert!(p.sizes.iter().all(|&n| n <= super::BINDING_VEC4S));
        let layout = mrpnn_nn::layout();
        let mut spans: Vec<(usize, usize, usize)> = layout
            .iter()
            .map(|t| {
                let (b, o) = p.at(&t.name);
                (b, o, o + super::vec4s(t))
            })
            .collect();
        spans.sort();
        for w in spans.windows(2) {
            assert!(w[0].0 != w[1].0 || w[0].2 <= w[1].1, "overlap: {w:?}");
        }
    }
}
