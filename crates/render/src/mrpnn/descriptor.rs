//! The descriptor of algorithm.md section 4: the gather pass over a queue of queries
//! ([`Gather`], `shaders/mrpnn/gather.wgsl`, reading the features and the stencil of
//! [`super::stencil`]) and the weights-free descriptor pass gen-data uses ([`DescriptorPass`]).
//! The CPU twin is [`super::descriptor_twin`].

use super::layout::{RECORD_STRIDE, record_features};
use super::queue::{PointQuery, Queue};
use super::stencil::FeaturesBindings;
use crate::gpu::bind::{Bindings, Group, bind_group};
use crate::gpu::kernel::Kernel;
use crate::shared::filter_probe::filtering_is_exact;
use crate::shared::lights::LightsBindings;
use crate::{FeatureInputs, GpuContext, GpuScene, RenderError, wgsl};
use bytemuck::{Pod, Zeroable};
use mrpnn_nn::Descriptor;

/// How the gather reads the feature textures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Lookups {
    /// [`Lookups::Filtered`] where the adapter's filtering is exact in f32 (lavapipe's is,
    /// `crate::shared::filter_probe`) and it has clamp-to-border addressing, else
    /// [`Lookups::Exact`]: the same features either way, the faster where they are the same.
    #[default]
    Auto,
    /// Texel loads interpolated in f32 (`descriptor_exact.wgsl`), as the CPU twin: the
    /// reference.
    Exact,
    /// One filtered sampler read per feature (`descriptor_filtered.wgsl`): fewer instructions
    /// where the texture unit interpolates, at the unit's weight precision (see
    /// docs/performance.md for its error against [`Lookups::Exact`]). Needs
    /// `ADDRESS_MODE_CLAMP_TO_BORDER` (the density reads zero outside the grid).
    Filtered,
}

impl Lookups {
    /// The import that provides the lookups.
    fn module(self) -> &'static str {
        match self {
            Lookups::Exact | Lookups::Auto => "mrpnn/descriptor_exact",
            Lookups::Filtered => "mrpnn/descriptor_filtered",
        }
    }

    /// What these lookups are on `ctx`'s adapter ([`Lookups::Auto`] decided).
    pub fn on(self, ctx: &GpuContext) -> Result<Lookups, RenderError> {
        if self != Lookups::Auto {
            return Ok(self);
        }
        let border = ctx
            .device
            .features()
            .contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER);
        Ok(if border && filtering_is_exact(ctx)? {
            Lookups::Filtered
        } else {
            Lookups::Exact
        })
    }
}

option_names!(Lookups, "lookups", Auto => "auto", Exact => "exact", Filtered => "filtered");

bind_group! {
    /// The gather's own bindings (`mrpnn/gather.wgsl`).
    pub struct GatherBindings in "mrpnn/gather" as Pass {
        /// [`GatherParams`].
        params: Uniform,
        /// The chunk's [`super::queue::ChunkParams`].
        chunk: Uniform,
        /// The queries.
        queries: Storage,
        /// The queue's counters (its length).
        query_count: Storage,
        /// The chunk's records.
        records: StorageTexture2dRgba32,
    }
}

/// Uniforms of `mrpnn/gather.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GatherParams {
    /// Unit vector toward the light (used as given).
    pub light: [f32; 3],
    /// HG asymmetry.
    pub g: f32,
    /// Single-scattering albedo (its first channel goes into the records).
    pub albedo: [f32; 3],
    /// Extinction per unit density.
    pub density_scale: f32,
}

crate::gpu_struct!(
    GatherParams,
    "mrpnn/gather",
    "GatherParams",
    [light, g, albedo, density_scale]
);

impl GatherParams {
    /// The parameters of `inputs` (checked; the light is used as given) and an albedo.
    pub fn new(inputs: &FeatureInputs, albedo: [f32; 3]) -> Result<GatherParams, RenderError> {
        inputs.validate()?;
        Ok(GatherParams {
            light: inputs.light,
            g: inputs.g,
            albedo,
            density_scale: inputs.density_scale,
        })
    }
}

/// The descriptor in a record (its features), with g and gamma for the query's view direction.
pub fn record_descriptor(record: &[f32], inputs: &FeatureInputs, omega: [f32; 3]) -> Descriptor {
    let l = inputs.light;
    let cos = omega[0] * l[0] + omega[1] * l[1] + omega[2] * l[2];
    record_features(record, inputs.g, cos.clamp(-1.0, 1.0).acos())
}

/// The gather pass (`mrpnn/gather.wgsl`): descriptor records for a queue's chunks.
pub struct Gather {
    lookups: Lookups,
    kernel: Kernel,
}

impl Gather {
    /// Compiles the kernel with exact lookups (the CPU twin's, whatever the adapter).
    pub fn new(ctx: &GpuContext) -> Result<Gather, RenderError> {
        Self::with_lookups(ctx, Lookups::Exact)
    }

    /// Compiles the kernel with `lookups` (decided for the adapter, [`Lookups::on`]);
    /// [`Lookups::Filtered`] fails with [`RenderError::Unsupported`] on an adapter without
    /// clamp-to-border addressing.
    pub fn with_lookups(ctx: &GpuContext, lookups: Lookups) -> Result<Gather, RenderError> {
        let lookups = lookups.on(ctx)?;
        let border = wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER;
        if lookups == Lookups::Filtered && !ctx.device.features().contains(border) {
            return Err(RenderError::Unsupported {
                adapter: ctx.adapter_info.name.clone(),
                problem: format!(
                    "filtered lookups need {border:?} (the density reads zero outside the grid); \
                     use the exact lookups"
                ),
            });
        }
        let module = wgsl::compose_with(
            "mrpnn/gather",
            &[(Lookups::Exact.module(), lookups.module())],
        )?;
        Ok(Gather {
            lookups,
            kernel: ctx.kernel(
                &module,
                "main",
                &[
                    FeaturesBindings::layout(),
                    LightsBindings::layout(),
                    GatherBindings::layout(),
                ],
            )?,
        })
    }

    /// The kernel (for indirect dispatches).
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// The lookups it reads with (never [`Lookups::Auto`]).
    pub fn lookups(&self) -> Lookups {
        self.lookups
    }

    /// One bind group per chunk of `queue`, with `params`.
    pub fn groups(&self, ctx: &GpuContext, queue: &Queue, params: &GatherParams) -> Vec<Group> {
        let params = ctx.uniform("gather params", params);
        queue
            .chunks
            .iter()
            .map(|chunk| {
                ctx.group(GatherBindings {
                    params: &params,
                    chunk,
                    queries: &queue.queries,
                    query_count: &queue.counters,
                    records: &queue.records_view,
                })
            })
            .collect()
    }
}

/// The weights-free descriptor pass: descriptors at given points, e.g. for training data.
pub struct DescriptorPass {
    gather: Gather,
}

impl DescriptorPass {
    /// Compiles the kernel.
    pub fn new(ctx: &GpuContext) -> Result<DescriptorPass, RenderError> {
        Ok(DescriptorPass {
            gather: Gather::new(ctx)?,
        })
    }

    /// The descriptor at each query; `scene` must be prepared for `inputs`
    /// ([`GpuScene::prepare`]).
    pub fn gather(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        inputs: &FeatureInputs,
        queries: &[PointQuery],
    ) -> Result<Vec<Descriptor>, RenderError> {
        if queries.is_empty() {
            return Ok(Vec::new());
        }
        let params = GatherParams::new(inputs, [1.0; 3])?;
        let queue = Queue::new(ctx, queries.len() as u32)?;
        queue.upload(ctx, queries);
        let groups = self.gather.groups(ctx, &queue, &params);
        let (features, lights) = (scene.features_group()?, scene.lights_group()?);
        let mut out = Vec::with_capacity(queries.len());
        for (c, group) in groups.iter().enumerate() {
            let n = queue.chunk_len(c, queries.len() as u32);
            let mut encoder = ctx.encoder();
            self.gather
                .kernel
                .encode(&mut encoder, &[features, lights, group], [n, 1, 1]);
            ctx.submit("the descriptor pass", encoder)?;
            let records = queue.read_records(ctx, n)?;
            let first = c * queue.chunk_size as usize;
            out.extend(
                records
                    .chunks_exact(RECORD_STRIDE)
                    .zip(&queries[first..])
                    .map(|(r, q)| record_descriptor(r, inputs, q.omega)),
            );
        }
        Ok(out)
    }
}
