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

use crate::mrpnn::NetworkMode;
use crate::{
    FeatureInputs, GpuContext, Majorant, NeuralRenderer, PassTimes, PathTracer,
    PrecomputedFeatures, ReferenceEstimate, RenderError, RenderSettings, Sampling, VolumeGpu,
};
use mrpnn_imaging::Image;
use mrpnn_nn::Weights;
use mrpnn_volume::DenseGrid;

/// Everything needed to render one volume: its GPU copy, the cached features, the MRPNN
/// kernel and the reference path tracer.
pub struct Renderer {
    volume: Option<VolumeGpu>,
    features: PrecomputedFeatures,
    neural: NeuralRenderer,
    tracer: PathTracer,
    last_rebuild: PassTimes,
}

impl Renderer {
    /// Compiles the kernels and uploads the network weights.
    pub fn new(ctx: &GpuContext, weights: &Weights) -> Result<Renderer, RenderError> {
        Ok(Renderer {
            volume: None,
            features: PrecomputedFeatures::new(ctx)?,
            neural: NeuralRenderer::new(ctx, weights)?,
            tracer: PathTracer::new(ctx)?,
            last_rebuild: PassTimes::default(),
        })
    }

    /// Uploads a volume and rebuilds its density mips (nothing if it is the same grid).
    pub fn set_volume(
        &mut self,
        ctx: &GpuContext,
        grid: &DenseGrid,
    ) -> Result<PassTimes, RenderError> {
        if self
            .volume
            .as_ref()
            .is_some_and(|v| v.key() == crate::volume_gpu::grid_key(grid))
        {
            return Ok(PassTimes::default());
        }
        let volume = VolumeGpu::upload(ctx, grid, Majorant::default())?;
        let t = self.features.set_volume(ctx, &volume)?;
        self.volume = Some(volume);
        Ok(t)
    }

    fn prepare(&mut self, ctx: &GpuContext, s: &RenderSettings) -> Result<&VolumeGpu, RenderError> {
        let volume = self.volume.as_ref().ok_or_else(|| {
            RenderError::InvalidParameter("no volume loaded (call set_volume first)".into())
        })?;
        self.last_rebuild = self.features.update(
            ctx,
            &FeatureInputs {
                light: s.sun_direction,
                density_scale: s.density_scale,
                g: s.g,
            },
        )?;
        Ok(volume)
    }

    /// What the last render had to rebuild (only what its parameters invalidated).
    pub fn last_rebuild(&self) -> PassTimes {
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
        let volume = self.volume.as_ref().expect("prepared");
        self.neural.render(
            ctx,
            volume,
            &self.features,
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
    ) -> Result<crate::MrpnnProgress, RenderError> {
        self.prepare(ctx, settings)?;
        let volume = self.volume.as_ref().expect("prepared");
        self.neural.start(
            ctx,
            volume,
            &self.features,
            settings,
            seed,
            NetworkMode::Enabled,
        )
    }

    /// Adds frames to a progressive MRPNN render.
    pub fn advance_mrpnn(
        &self,
        ctx: &GpuContext,
        p: &mut crate::MrpnnProgress,
        frames: u32,
    ) -> Result<(), RenderError> {
        self.neural.advance(ctx, p, frames)
    }

    /// Renders the next `rows` rows of a progressive MRPNN frame (see
    /// [`NeuralRenderer::advance_rows`]).
    pub fn advance_mrpnn_rows(
        &self,
        ctx: &GpuContext,
        p: &mut crate::MrpnnProgress,
        rows: u32,
    ) -> Result<(), RenderError> {
        self.neural.advance_rows(ctx, p, rows)
    }

    /// Starts a progressive reference render.
    pub fn start_reference(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        seed: u32,
    ) -> Result<crate::PathTraceProgress, RenderError> {
        let volume = self.volume.as_ref().ok_or_else(|| {
            RenderError::InvalidParameter("no volume loaded (call set_volume first)".into())
        })?;
        self.tracer.start(ctx, volume, settings, seed, true)
    }

    /// Adds samples per pixel to a progressive reference render.
    pub fn advance_reference(
        &self,
        ctx: &GpuContext,
        p: &mut crate::PathTraceProgress,
        samples: u32,
    ) -> Result<(), RenderError> {
        self.tracer.advance(ctx, p, samples)
    }

    /// How many times each feature has been built (caching is visible here).
    pub fn rebuild_counts(&self) -> crate::RebuildCounts {
        self.features.counts()
    }

    /// The reference path tracer on the same scene.
    pub fn reference(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        sampling: Sampling,
        progress: impl FnMut(u32, u32),
    ) -> Result<ReferenceEstimate, RenderError> {
        let volume = self.volume.as_ref().ok_or_else(|| {
            RenderError::InvalidParameter("no volume loaded (call set_volume first)".into())
        })?;
        self.tracer
            .render(ctx, volume, settings, sampling, progress)
    }

    /// Descriptors and network outputs at given points (the kernel's point mode), with the
    /// features brought up to date for `settings`.
    pub fn evaluate_points(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        queries: &[crate::PointQuery],
    ) -> Result<Vec<crate::PointResult>, RenderError> {
        self.prepare(ctx, settings)?;
        let volume = self.volume.as_ref().expect("prepared");
        self.neural
            .evaluate_points(ctx, volume, &self.features, settings, queries)
    }

    /// The cached features.
    pub fn features(&self) -> &PrecomputedFeatures {
        &self.features
    }
}
