//! Labelling points: their descriptors (the render kernel's gather) and their labels (GPU
//! random walks with per-order sums), in a shard's layout ([`Labelled`]).

use crate::DatagenError;
use crate::shards::write_tensors;
use mrpnn_nn::DESCRIPTOR_WIDTH;
use mrpnn_render::{
    DescriptorPass, FeatureInputs, GpuContext, GpuScene, LabelWalker, PointQuery, WalkQuery,
    WalkSettings, WalkStats,
};
use std::collections::HashMap;

/// What one unit produced.
#[derive(Clone, Debug, Default)]
pub struct UnitReport {
    /// Points labelled.
    pub points: usize,
    /// Of those, how many lie at a later vertex of their sampling walk
    /// ([`Ranges::path_vertices`]), not at a first collision.
    pub later_vertices: usize,
    /// Walk counters.
    pub stats: WalkStats,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Descriptors, queries and labels of labelled points, in the shard's layout.
#[derive(Default)]
pub(crate) struct Labelled {
    pub(crate) descriptors: Vec<f32>,
    pub(crate) queries: Vec<f32>,
    pub(crate) labels: Vec<mrpnn_render::PointLabel>,
}

impl Labelled {
    /// The shard file's bytes, with `meta` as its metadata.
    pub(crate) fn into_shard(self, meta: HashMap<String, String>) -> Vec<u8> {
        let n = self.labels.len();
        let k = self
            .labels
            .iter()
            .map(|l| l.orders.len())
            .max()
            .unwrap_or(0)
            .max(1);
        let mut orders = vec![0f32; n * k];
        for (i, l) in self.labels.iter().enumerate() {
            orders[i * k..i * k + l.orders.len()].copy_from_slice(&l.orders);
        }
        let mean: Vec<f32> = self.labels.iter().map(|l| l.mean).collect();
        let err: Vec<f32> = self.labels.iter().map(|l| l.std_error).collect();
        write_tensors(
            &[
                ("descriptor", vec![n, DESCRIPTOR_WIDTH], &self.descriptors),
                ("orders", vec![n, k], &orders),
                ("label_mean", vec![n], &mean),
                ("label_std_error", vec![n], &err),
                ("query", vec![n, 7], &self.queries),
            ],
            meta,
        )
    }
}

/// The passes that turn points into descriptors and labels.
pub(crate) struct Labeller<'a> {
    pub(crate) walker: &'a LabelWalker,
    pub(crate) descriptors: &'a DescriptorPass,
    pub(crate) batch: usize,
}

impl Labeller<'_> {
    /// Gathers the descriptors of `points` and labels them by random walks (query ids from
    /// `id_base`), appending both to `out`; `progress(points_done)` after each label batch.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn label(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        (inputs, walk): (&FeatureInputs, &WalkSettings),
        points: &[PointQuery],
        id_base: u32,
        out: &mut Labelled,
        report: &mut UnitReport,
        progress: &mut impl FnMut(usize),
    ) -> Result<(), DatagenError> {
        let results = self.descriptors.gather(ctx, scene, inputs, points)?;
        let walk_queries: Vec<WalkQuery> = points
            .iter()
            .enumerate()
            .map(|(i, p)| WalkQuery {
                u: p.u,
                g: inputs.g,
                omega: p.omega,
                id: id_base.wrapping_add(i as u32),
            })
            .collect();
        for chunk in walk_queries.chunks(self.batch.max(1)) {
            let (l, s) = self.walker.walk(ctx, scene, walk, chunk)?;
            out.labels.extend(l);
            report.stats += s;
            report.points += chunk.len();
            progress(report.points);
        }
        for (d, q) in results.iter().zip(&walk_queries) {
            out.descriptors.extend_from_slice(&d.density);
            out.descriptors.extend_from_slice(&d.transmittance);
            out.descriptors.extend_from_slice(&d.phase);
            out.descriptors.push(d.g);
            out.descriptors.push(d.gamma);
            out.queries.extend_from_slice(&q.u);
            out.queries.extend_from_slice(&q.omega);
            out.queries.push(q.g);
        }
        Ok(())
    }
}
