//! The 192-point stencil of algorithm.md section 3 (data: `stencil.json`, the project's copy of
//! `shared/reference/stencil.json`; its order is part of the network).

use serde::Deserialize;

/// Layers of the stencil.
pub const LAYERS: usize = 12;
/// Low-frequency (view-frame) layers: 0-7.
pub const LOW_LAYERS: usize = 8;
/// High-frequency (light-ray) layers: 8-11.
pub const HIGH_LAYERS: usize = 4;
/// Points in all layers.
pub const POINTS: usize = 192;

/// One stencil layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Density mip level it samples.
    pub mip: u32,
    /// Offset distance used for the phase half-angle: the radius (layers 0-7) or, per point,
    /// the distance along the light (layers 8-11), unit-cube lengths.
    pub radius: f32,
    /// Unit-frame points (layers 0-7), to be scaled by `radius` and rotated into the view frame.
    pub points: Vec<[f32; 3]>,
    /// Distances along the light (layers 8-11), unit-cube lengths.
    pub distances: Vec<f32>,
}

impl Layer {
    /// Points in this layer.
    pub fn len(&self) -> usize {
        self.points.len().max(self.distances.len())
    }

    /// Whether the layer is empty (never).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The whole stencil.
#[derive(Clone, Debug, PartialEq)]
pub struct Stencil {
    /// The 12 layers in order.
    pub layers: Vec<Layer>,
}

#[derive(Deserialize)]
struct RawLayer {
    mip: u32,
    radius: Option<f64>,
    #[serde(default)]
    points: Vec<[f64; 3]>,
    #[serde(default)]
    distances_along_light: Vec<f64>,
}

#[derive(Deserialize)]
struct RawStencil {
    layers: Vec<RawLayer>,
}

impl Stencil {
    /// The stencil the network was trained with.
    pub fn mrpnn() -> Stencil {
        let raw: RawStencil =
            serde_json::from_str(include_str!("stencil.json")).expect("embedded stencil parses");
        let layers = raw
            .layers
            .into_iter()
            .map(|l| Layer {
                mip: l.mip,
                radius: l.radius.unwrap_or(0.0) as f32,
                points: l.points.iter().map(|p| p.map(|v| v as f32)).collect(),
                distances: l.distances_along_light.iter().map(|&d| d as f32).collect(),
            })
            .collect();
        Stencil { layers }
    }

    /// Index of the first point of each layer (and the total at the end).
    pub fn layer_starts(&self) -> Vec<usize> {
        let mut s = vec![0];
        for l in &self.layers {
            s.push(s.last().unwrap() + l.len());
        }
        s
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn stencil_matches_algorithm_section_3() {
        let s = super::Stencil::mrpnn();
        assert_eq!(s.layers.len(), super::LAYERS);
        let sizes: Vec<usize> = s.layers.iter().map(|l| l.len()).collect();
        assert_eq!(sizes, [8, 8, 16, 16, 16, 32, 32, 32, 8, 8, 8, 8]);
        let mips: Vec<u32> = s.layers.iter().map(|l| l.mip).collect();
        assert_eq!(mips, [0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3]);
        assert_eq!(s.layers[0].points[0], [0.0; 3], "point 0 is the centre");
        assert!((s.layers[7].radius - 114.9 / 256.0).abs() < 1e-6);
        assert!((s.layers[9].distances[0] - 9.5 / 256.0).abs() < 1e-7);
        assert_eq!(*s.layer_starts().last().unwrap(), super::POINTS);
    }
}
