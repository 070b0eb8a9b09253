//! Point mode: the gather and network passes of a frame on given points instead of a frame's
//! collisions (for tests, the quality table and the trainer's checks).

use super::descriptor::{GatherParams, record_descriptor};
use super::frame::NeuralKernel;
use super::layout::RECORD_STRIDE;
use super::network::{NetworkParams, NetworkWeights};
use super::queue::{PointQuery, Queue};
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, RenderSettings};
use mrpnn_nn::Descriptor;

/// What the kernel computed at one query point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The stencil features (g and gamma filled from the settings and the query).
    pub descriptor: Descriptor,
    /// Decoded S_ms per channel.
    pub s_ms: [f32; 3],
}

impl NeuralKernel {
    /// The descriptor and the network's output at given points; `scene` must be prepared for
    /// `settings`.
    pub fn evaluate_points(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        weights: &NetworkWeights,
        settings: &RenderSettings,
        queries: &[PointQuery],
    ) -> Result<Vec<PointResult>, RenderError> {
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        self.network.check(weights)?;
        let inputs = FeatureInputs::of(settings);
        let queue = Queue::new(ctx, queries.len() as u32)?;
        queue.upload(ctx, queries);
        let gather = self
            .gather
            .groups(ctx, &queue, &GatherParams::new(&inputs, settings.albedo)?);
        let network = self.network.groups(
            ctx,
            &queue,
            &NetworkParams {
                albedo: settings.albedo,
                record_albedo: 0,
            },
        );
        let (features, lights) = (scene.features_group()?, scene.lights_group()?);
        let mut out = Vec::with_capacity(queries.len());
        for (c, (g, n)) in gather.iter().zip(&network).enumerate() {
            let len = queue.chunk_len(c, queries.len() as u32);
            let mut encoder = ctx.encoder();
            self.gather
                .kernel()
                .encode(&mut encoder, &[features, lights, g], [len, 1, 1]);
            self.network
                .kernel()
                .encode(&mut encoder, &[weights.group(), n], [len, 1, 1]);
            ctx.submit("the point-mode passes", encoder)?;
            let records = queue.read_records(ctx, len)?;
            let s = queue.read_s_ms(ctx, len)?;
            let first = c * queue.chunk_size as usize;
            out.extend(
                records
                    .chunks_exact(RECORD_STRIDE)
                    .zip(s)
                    .zip(&queries[first..])
                    .map(|((r, s), q)| PointResult {
                        descriptor: record_descriptor(r, &inputs, q.omega),
                        s_ms: [s[0], s[1], s[2]],
                    }),
            );
        }
        Ok(out)
    }
}
