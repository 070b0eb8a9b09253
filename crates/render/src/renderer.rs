//! The library's front door: load a volume, set scene parameters, render MRPNN frames or the
//! reference, read back an image.
//!
//! ```no_run
//! use mrpnn_render::{GpuContext, Renderer, RenderSettings};
//! let ctx = GpuContext::new()?;
//! let weights = mrpnn_nn::Weights::load("mrpnn.safetensors".as_ref())?;
//! let mut renderer = Renderer::new(&ctx, &weights)?;
//! renderer.set_volume(&ctx, &mrpnn_volume::procedural::default_cloud())?;
//! let settings = RenderSettings::from_scene(&mrpnn_scene::Scene::default_scene());
//! let image = renderer.render(&ctx, &settings, 64, 1, |_, _| {})?;
//! image.write_exr("cloud.exr".as_ref())?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! For more control (several weights on one scene, the descriptor pass, the label walks),
//! compose a [`GpuScene`] with the kernels ([`crate::mrpnn`], [`crate::reference`],
//! [`crate::labels`]) directly, as `Renderer` does.

use crate::mrpnn::frame::{
    FrameBreakdown, KernelOptions, MrpnnProgress, NetworkMode, NeuralKernel,
};
use crate::mrpnn::network::NetworkWeights;
use crate::mrpnn::points::PointResult;
use crate::reference::path_trace::{PathTraceProgress, PathTracer, ReferenceEstimate, Sampling};
use crate::shared::medium::MediumSource;
use crate::{
    GpuContext, GpuScene, PointQuery, Products, RebuildCounts, Rebuilt, RenderError, RenderSettings,
};
use mrpnn_imaging::Image;
use mrpnn_nn::Weights;

/// One scene with the MRPNN kernel, its weights and the reference path tracer.
pub struct Renderer {
    scene: Option<GpuScene>,
    neural: NeuralKernel,
    weights: NetworkWeights,
    tracer: PathTracer,
    last_rebuild: Rebuilt,
}

impl Renderer {
    /// Compiles the kernels and uploads the network weights.
    pub fn new(ctx: &GpuContext, weights: &Weights) -> Result<Renderer, RenderError> {
        Self::with_options(ctx, weights, KernelOptions::default())
    }

    /// [`Self::new`] with the MRPNN kernels compiled with `options`.
    pub fn with_options(
        ctx: &GpuContext,
        weights: &Weights,
        options: KernelOptions,
    ) -> Result<Renderer, RenderError> {
        let neural = NeuralKernel::with_options(ctx, options)?;
        Ok(Renderer {
            scene: None,
            weights: neural.upload_weights(ctx, weights),
            neural,
            tracer: PathTracer::new(ctx)?,
            last_rebuild: Rebuilt::default(),
        })
    }

    /// [`Self::with_options`] and [`Self::set_volume`] with the features `settings` need
    /// already built, the kernels compiled on a second thread meanwhile: on lavapipe the
    /// network's pipeline takes ~0.7 s of JIT, about what the volume's upload and features take
    /// beside it.
    pub fn with_volume(
        ctx: &GpuContext,
        weights: &Weights,
        options: KernelOptions,
        grid: &(impl MediumSource + Sync),
        settings: &RenderSettings,
    ) -> Result<Renderer, RenderError> {
        let (kernels, scene) = crate::platform::join(
            || Self::with_options(ctx, weights, options),
            || {
                GpuScene::new(ctx, grid).and_then(|mut scene| {
                    let rebuilt = scene.prepare(ctx, settings, Products::Mrpnn)?;
                    Ok((scene, rebuilt))
                })
            },
        );
        let renderer =
            kernels.map_err(|_| RenderError::Gpu("compiling the kernels panicked".into()))?;
        let (renderer, scene) = (renderer?, scene?);
        let mut renderer = renderer;
        (renderer.scene, renderer.last_rebuild) = (Some(scene.0), scene.1);
        Ok(renderer)
    }

    /// Uploads a volume (nothing if it is the same grid); its features are built by the next
    /// render.
    pub fn set_volume(
        &mut self,
        ctx: &GpuContext,
        grid: &impl MediumSource,
    ) -> Result<(), RenderError> {
        match &mut self.scene {
            Some(scene) => {
                scene.set_volume(ctx, grid)?;
            }
            None => self.scene = Some(GpuScene::new(ctx, grid)?),
        }
        Ok(())
    }

    /// The MRPNN kernels (e.g. for [`NeuralKernel::describe`]).
    pub fn neural(&self) -> &NeuralKernel {
        &self.neural
    }

    /// Replaces the network's weights.
    pub fn set_weights(&mut self, ctx: &GpuContext, weights: &Weights) {
        self.weights = self.neural.upload_weights(ctx, weights);
    }

    /// The scene (an error before [`Self::set_volume`]).
    pub fn scene(&self) -> Result<&GpuScene, RenderError> {
        self.scene.as_ref().ok_or_else(no_volume)
    }

    /// Brings the scene up to date for an MRPNN render with `s`.
    fn prepare(&mut self, ctx: &GpuContext, s: &RenderSettings) -> Result<(), RenderError> {
        let scene = self.scene.as_mut().ok_or_else(no_volume)?;
        self.last_rebuild = scene.prepare(ctx, s, Products::Mrpnn)?;
        Ok(())
    }

    /// What the last MRPNN render had to rebuild (only what its parameters invalidated).
    pub fn last_rebuild(&self) -> Rebuilt {
        self.last_rebuild
    }

    /// Renders `frames` MRPNN frames (1 sample per pixel each) and returns their mean radiance.
    pub fn render(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        frames: u32,
        seed: u32,
        progress: impl FnMut(u32, u32),
    ) -> Result<Image, RenderError> {
        self.render_mode(ctx, settings, frames, seed, NetworkMode::Enabled, progress)
    }

    /// Like [`Renderer::render`], with the network forced on or off.
    pub fn render_mode(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        frames: u32,
        seed: u32,
        mode: NetworkMode,
        progress: impl FnMut(u32, u32),
    ) -> Result<Image, RenderError> {
        self.prepare(ctx, settings)?;
        self.neural.render(
            ctx,
            self.scene()?,
            &self.weights,
            settings,
            frames,
            seed,
            mode,
            progress,
        )
    }

    /// Starts a progressive MRPNN render (features brought up to date for `settings`).
    pub fn start_mrpnn(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        seed: u32,
    ) -> Result<MrpnnProgress, RenderError> {
        self.prepare(ctx, settings)?;
        self.neural.start(
            ctx,
            self.scene()?,
            &self.weights,
            settings,
            seed,
            NetworkMode::Enabled,
        )
    }

    /// Adds frames to a progressive MRPNN render.
    pub fn advance_mrpnn(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        frames: u32,
    ) -> Result<(), RenderError> {
        self.neural.advance(ctx, p, frames)
    }

    /// Renders the next `rows` rows of a progressive MRPNN frame (see
    /// [`NeuralKernel::advance_rows`]).
    pub fn advance_mrpnn_rows(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        self.neural.advance_rows(ctx, p, rows)
    }

    /// Renders one more frame of a progressive MRPNN render and says where its time went (see
    /// [`NeuralKernel::profile_frame`]).
    pub fn profile_mrpnn(
        &self,
        ctx: &GpuContext,
        p: &mut MrpnnProgress,
    ) -> Result<FrameBreakdown, RenderError> {
        self.neural.profile_frame(ctx, p)
    }

    /// Starts a progressive reference render.
    pub fn start_reference(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        seed: u32,
    ) -> Result<PathTraceProgress, RenderError> {
        let scene = self.scene.as_mut().ok_or_else(no_volume)?;
        self.tracer.start(ctx, scene, settings, seed, true)
    }

    /// Adds samples per pixel to a progressive reference render.
    pub fn advance_reference(
        &self,
        ctx: &GpuContext,
        p: &mut PathTraceProgress,
        samples: u32,
    ) -> Result<(), RenderError> {
        self.tracer.advance(ctx, p, samples)
    }

    /// How many times each feature has been built (caching is visible here).
    pub fn rebuild_counts(&self) -> RebuildCounts {
        self.scene
            .as_ref()
            .map(GpuScene::counts)
            .unwrap_or_default()
    }

    /// The reference path tracer on the same scene.
    pub fn reference(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        sampling: Sampling,
        progress: impl FnMut(u32, u32),
    ) -> Result<ReferenceEstimate, RenderError> {
        let scene = self.scene.as_mut().ok_or_else(no_volume)?;
        self.tracer.render(ctx, scene, settings, sampling, progress)
    }

    /// Descriptors and network outputs at given points (the kernel's point mode), with the
    /// features brought up to date for `settings`.
    pub fn evaluate_points(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        queries: &[PointQuery],
    ) -> Result<Vec<PointResult>, RenderError> {
        self.prepare(ctx, settings)?;
        self.neural
            .evaluate_points(ctx, self.scene()?, &self.weights, settings, queries)
    }
}

fn no_volume() -> RenderError {
    RenderError::InvalidParameter("no volume loaded (call set_volume first)".into())
}
