//! The plain-Rust forward pass of algorithm.md section 5 (f32, the GPU kernel's twin).

use crate::Weights;
use crate::layout::STREAMS;
use crate::stencil::{HIGH_LAYERS, LOW_LAYERS, POINTS, Stencil};

/// Width of the albedo-independent feature vector (low A|B|C, high A|B|C).
pub const FEATURE_WIDTH: usize = 120;

/// Per-point features of a descriptor: density, transmittance and phase for every stencil point.
pub const FEATURES: usize = 3 * POINTS;

/// A descriptor as the trainer stores it: the features, then g and gamma.
pub const DESCRIPTOR_WIDTH: usize = FEATURES + 2;

/// The density feature's normaliser: a point's feature is `ln(1 + eps * rho / 64)`
/// (algorithm.md section 4), `eps` the density scale and `rho` the mip's density there.
pub const DENSITY_NORMALISER: f32 = 64.0;

/// The per-point features of one sample (algorithm.md section 4), stencil order, plus its scalars.
#[derive(Clone, Debug, PartialEq)]
pub struct Descriptor {
    /// `ln(1 + eps * rho_m / DENSITY_NORMALISER)` per point.
    pub density: Vec<f32>,
    /// `T_t` per point.
    pub transmittance: Vec<f32>,
    /// Phase feature per point.
    pub phase: Vec<f32>,
    /// HG asymmetry.
    pub g: f32,
    /// Angle between view and light directions, radians.
    pub gamma: f32,
}

impl Descriptor {
    fn stream(&self, s: usize) -> &[f32] {
        match s {
            0 => &self.density,
            1 => &self.transmittance,
            _ => &self.phase,
        }
    }
}

fn relu(v: f32) -> f32 {
    v.max(0.0)
}

fn sigmoid(v: f32) -> f32 {
    1.0 / (1.0 + (-v).exp())
}

/// `S_ms = max(exp(yhat) - 1, 0) * albedo^4` (algorithm.md section 5, decode).
pub fn decode(yhat: f32, albedo: f32) -> f32 {
    let a2 = albedo * albedo;
    (yhat.exp() - 1.0).max(0.0) * (a2 * a2)
}

/// The network with its weights.
pub struct Network {
    w: Weights,
    layer_starts: Vec<usize>,
}

impl Network {
    /// Wraps checked weights.
    pub fn new(weights: Weights) -> Network {
        Network {
            w: weights,
            layer_starts: Stencil::mrpnn().layer_starts(),
        }
    }

    fn layer_range(&self, k: usize) -> std::ops::Range<usize> {
        self.layer_starts[k]..self.layer_starts[k + 1]
    }

    /// The weights.
    pub fn weights(&self) -> &Weights {
        &self.w
    }

    fn dense(&self, name: &str, x: &[f32], bias: bool) -> Vec<f32> {
        let w = self.w.get(&format!("{name}.weight"));
        let n = x.len();
        let rows = w.len() / n;
        let mut y: Vec<f32> = (0..rows)
            .map(|r| {
                w[r * n..(r + 1) * n]
                    .iter()
                    .zip(x)
                    .map(|(a, b)| a * b)
                    .sum()
            })
            .collect();
        if bias {
            for (v, b) in y.iter_mut().zip(self.w.get(&format!("{name}.bias"))) {
                *v += b;
            }
        }
        y
    }

    fn se(&self, name: &str, input: &[f32]) -> Vec<f32> {
        let h: Vec<f32> = self
            .dense(&format!("{name}.fc1"), input, false)
            .into_iter()
            .map(relu)
            .collect();
        self.dense(&format!("{name}.fc2"), &h, false)
            .into_iter()
            .map(sigmoid)
            .collect()
    }

    /// The albedo-independent stage: the 120 features and the 72 pool slots (layer means
    /// then maxes, 3 streams each).
    pub fn features(&self, d: &Descriptor) -> (Vec<f32>, Vec<f32>) {
        assert!(
            d.density.len() == POINTS && d.transmittance.len() == POINTS && d.phase.len() == POINTS
        );
        let mut pool = vec![0f32; 72];
        let mut scales = [[0f32; 3]; 12];
        for (k, scale) in scales.iter_mut().enumerate() {
            let r = self.layer_range(k);
            let mut se_in = [0f32; 8];
            for s in 0..3 {
                let v = &d.stream(s)[r.clone()];
                let mean = v.iter().sum::<f32>() / v.len() as f32;
                let max = v.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                se_in[s] = mean;
                se_in[3 + s] = max;
                pool[3 * k + s] = mean;
                pool[36 + 3 * k + s] = max;
            }
            se_in[6] = d.g;
            se_in[7] = d.gamma;
            let name = if k < LOW_LAYERS {
                format!("low.se{k}")
            } else {
                format!("high.se{}", k - LOW_LAYERS)
            };
            let sc = self.se(&name, &se_in);
            scale.copy_from_slice(&sc);
        }
        let mut out = Vec::with_capacity(FEATURE_WIDTH);
        let mut high = Vec::with_capacity(24);
        for (s, stream) in STREAMS.iter().enumerate() {
            let raw = |k: usize| &d.stream(s)[self.layer_range(k)];
            let scaled = |k: usize| {
                raw(k)
                    .iter()
                    .map(|v| v * scales[k][s])
                    .collect::<Vec<f32>>()
            };
            let add =
                |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| x + y).collect::<Vec<f32>>();
            let block = |k: usize, x: &[f32]| -> Vec<f32> {
                self.dense(&format!("low.{stream}.block{k}"), x, true)
                    .into_iter()
                    .map(relu)
                    .collect()
            };
            // Low-frequency branch.
            let mut h = add(&block(0, &scaled(0)), raw(0));
            let d1 = block(1, &add(&scaled(1), &h));
            h = [d1, raw(1).to_vec()].concat();
            for k in 2..4 {
                h = add(&block(k, &add(&scaled(k), &h)), raw(k));
            }
            let d4 = block(4, &add(&scaled(4), &h));
            h = [d4, raw(4).to_vec()].concat();
            for k in 5..8 {
                h = add(&block(k, &add(&scaled(k), &h)), raw(k));
            }
            out.extend(block(8, &h));
            // High-frequency branch.
            let hblock = |k: usize, x: &[f32]| -> Vec<f32> {
                self.dense(&format!("high.{stream}.block{k}"), x, true)
                    .into_iter()
                    .map(relu)
                    .collect()
            };
            let mut gk = add(&hblock(0, &scaled(8)), raw(8));
            for k in 1..HIGH_LAYERS {
                gk = add(&hblock(k, &add(&scaled(8 + k), &gk)), raw(8 + k));
            }
            high.extend(hblock(4, &gk));
        }
        out.extend(high);
        (out, pool)
    }

    /// The albedo stage for one channel's albedo: `yhat` (before decoding).
    pub fn albedo_stage(&self, features: &[f32], pool: &[f32], d: &Descriptor, albedo: f32) -> f32 {
        let a4 = albedo.powi(4);
        let scalars = [d.g, d.gamma, a4];
        let e: Vec<f32> = self
            .dense("albedo.embed", &scalars, true)
            .into_iter()
            .map(relu)
            .collect();
        let global: Vec<f32> = [pool, &scalars[..]].concat();
        let s = self.se("albedo.se", &global);
        let segments = [0..32, 32..64, 64..96, 96..104, 104..112, 112..120];
        let mut z = features.to_vec();
        for (seg, scale) in segments.iter().zip(&s) {
            for v in &mut z[seg.clone()] {
                *v *= scale;
            }
        }
        z.extend(e);
        let mut y = z;
        for k in 0..4 {
            y = self
                .dense(&format!("albedo.reduce{k}"), &y, true)
                .into_iter()
                .map(relu)
                .collect();
        }
        for b in 0..6 {
            let a: Vec<f32> = self
                .dense(&format!("albedo.res{b}.fca"), &y, true)
                .into_iter()
                .map(relu)
                .collect();
            let r: Vec<f32> = self
                .dense(&format!("albedo.res{b}.fcb"), &a, true)
                .into_iter()
                .map(relu)
                .collect();
            for (v, dv) in y.iter_mut().zip(r) {
                *v += dv;
            }
        }
        relu(self.dense("albedo.output", &y, true)[0])
    }

    /// Decoded `S_ms` per colour channel; equal channels run the albedo stage once.
    pub fn s_ms(&self, d: &Descriptor, albedo: [f32; 3]) -> [f32; 3] {
        let (features, pool) = self.features(d);
        let mut out = [0f32; 3];
        for c in 0..3 {
            out[c] = match (0..c).find(|&p| albedo[p] == albedo[c]) {
                Some(p) => out[p],
                None => decode(self.albedo_stage(&features, &pool, d, albedo[c]), albedo[c]),
            };
        }
        out
    }
}
