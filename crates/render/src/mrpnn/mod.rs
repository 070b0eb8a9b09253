//! The MRPNN renderer of algorithm.md section 6: its kernels ([`NeuralKernel`]), the frame
//! ([`frame`]: read [`NeuralKernel::record_band`] first), the queue of collisions the network
//! sees ([`queue`], with the record layout passes hand each other in [`layout`]), the
//! descriptor gather ([`descriptor`], CPU twin [`descriptor_twin`]), the network ([`network`])
//! and point mode ([`points`]). Stateless: a render takes a [`crate::GpuScene`] and the
//! [`NetworkWeights`].

pub mod descriptor;
pub mod descriptor_twin;
pub mod frame;
pub mod layout;
pub mod network;
pub mod points;
pub mod queue;

use crate::gpu::bind::Bindings;
use crate::gpu::kernel::Kernel;
use crate::shared::lights::LightsBindings;
use crate::{GpuContext, RenderError, wgsl};
use descriptor::{Gather, Lookups};
use frame::{ResolveBindings, TrackBindings};
use network::{NetworkPass, NetworkWeights, Precision};

/// Whether the network runs (MRPNN) or is forced to zero (single scattering only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NetworkMode {
    /// The full method.
    Enabled,
    /// S_ms = 0: only the single scattering term remains (the baseline of the oracle test).
    SingleScatterOnly,
}

/// What the MRPNN kernels are compiled with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KernelOptions {
    /// How the descriptor gather reads the feature textures.
    pub lookups: Lookups,
    /// The network's arithmetic.
    pub precision: Precision,
}

/// The compiled MRPNN kernels (render and point mode).
pub struct NeuralKernel {
    lookups: Lookups,
    pub(crate) track: Kernel,
    pub(crate) args: Kernel,
    pub(crate) gather: Gather,
    pub(crate) network: NetworkPass,
    pub(crate) resolve: Kernel,
}

impl NeuralKernel {
    /// Compiles the kernels with the default options.
    pub fn new(ctx: &GpuContext) -> Result<NeuralKernel, RenderError> {
        Self::with_options(ctx, KernelOptions::default())
    }

    /// Compiles the kernels with `options`.
    pub fn with_options(
        ctx: &GpuContext,
        options: KernelOptions,
    ) -> Result<NeuralKernel, RenderError> {
        let gather = Gather::with_lookups(ctx, options.lookups)?;
        let network = NetworkPass::with_shape(ctx, options.precision.shape_on(ctx))?;
        // The chunks' indirect arguments are counted in workgroups of the gather's width.
        debug_assert_eq!(
            gather.kernel().workgroup_width(),
            network.kernel().workgroup_width()
        );
        Ok(NeuralKernel {
            lookups: options.lookups,
            track: ctx.kernel(
                &wgsl::compose("mrpnn/track")?,
                "main",
                &[
                    crate::shared::medium::MediumBindings::layout(),
                    LightsBindings::layout(),
                    TrackBindings::layout(),
                ],
            )?,
            args: queue::args_kernel(ctx)?,
            gather,
            network,
            resolve: ctx.kernel(
                &wgsl::compose("mrpnn/resolve")?,
                "main",
                &[LightsBindings::layout(), ResolveBindings::layout()],
            )?,
        })
    }

    /// Uploads checked `weights` in the form this kernel's network reads.
    pub fn upload_weights(&self, ctx: &GpuContext, weights: &mrpnn_nn::Weights) -> NetworkWeights {
        NetworkWeights::upload_for(ctx, weights, self.network.shape())
    }

    /// The network's shape (whether it runs in f16, how it reads its weights).
    pub fn network_shape(&self) -> network::shape::Shape {
        self.network.shape()
    }

    /// What the kernels were compiled with, e.g. "exact lookups, f32 generated/network_textures".
    pub fn describe(&self) -> String {
        let shape = self.network.shape();
        format!(
            "{} lookups, {} {}",
            self.lookups,
            if shape.half { "f16" } else { "f32" },
            shape.module()
        )
    }
}
