//! The render session: which renderer fills the view, its progressive accumulation, and the
//! display pass that turns it into the viewport texture each refresh.

use crate::pacing::Pacing;
use eframe::egui_wgpu::wgpu;
use mrpnn_imaging::ToneMap;
use mrpnn_render::display::tonemap::{Tonemapper, View};
use mrpnn_render::{GpuContext, MrpnnProgress, PathTraceProgress, RenderSettings, Renderer};
use web_time::Instant;

/// Which renderer fills the view.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Mode {
    Mrpnn,
    Reference,
}

enum Progress {
    Mrpnn(Box<MrpnnProgress>),
    Reference(Box<PathTraceProgress>),
}

impl Progress {
    fn samples(&self) -> u32 {
        match self {
            Progress::Mrpnn(p) => p.frames(),
            Progress::Reference(p) => p.samples(),
        }
    }
    fn buffer(&self) -> &wgpu::Buffer {
        match self {
            Progress::Mrpnn(p) => p.mean_buffer(),
            Progress::Reference(p) => p.mean_buffer(),
        }
    }
}

/// How the accumulated radiance is shown.
#[derive(Clone, Copy, Debug)]
pub struct Display {
    /// Stops.
    pub exposure: f32,
    pub tone_map: ToneMap,
    pub view: View,
}

/// The GPU side of the viewer: the renderer, the display pass, the viewport texture and the
/// accumulation in progress.
pub struct Session {
    pub ctx: GpuContext,
    pub renderer: Renderer,
    tonemapper: Tonemapper,
    /// Image width and height, pixels.
    size: (u32, u32),
    pub mode: Mode,
    progress: Option<Progress>,
    /// The viewport texture that `texture_view` (and egui's texture) show.
    pub texture: wgpu::Texture,
    pub texture_view: wgpu::TextureView,
    // The last reference image (copied from the path tracer while it runs), for the split and
    // difference views.
    last_reference: wgpu::Buffer,
    pub has_reference: bool,
    // Network evaluations per MRPNN frame (read back once per restart).
    evaluations_per_frame: Option<u64>,
    /// How much each refresh renders, and the frame times since the restart.
    pub pacing: Pacing,
}

/// The viewport texture and the last reference image of a `size` image.
fn viewport_targets(
    ctx: &GpuContext,
    (width, height): (u32, u32),
) -> (wgpu::Texture, wgpu::TextureView, wgpu::Buffer) {
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("viewport"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let last_reference = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("last reference"),
        size: width as u64 * height as u64 * 16,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    (texture, view, last_reference)
}

impl Session {
    /// A session of `size` (width, height) pixels on `ctx` (the renderer holds no volume yet).
    pub fn new(
        ctx: GpuContext,
        renderer: Renderer,
        size: (u32, u32),
        mode: Mode,
    ) -> Result<Session, String> {
        let tonemapper = Tonemapper::new(&ctx).map_err(|e| e.to_string())?;
        let (texture, texture_view, last_reference) = viewport_targets(&ctx, size);
        Ok(Session {
            ctx,
            renderer,
            tonemapper,
            size,
            mode,
            progress: None,
            texture,
            texture_view,
            last_reference,
            has_reference: false,
            evaluations_per_frame: None,
            pacing: Pacing::default(),
        })
    }

    /// Image width and height, pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Changes the image size: new viewport texture (re-register [`Self::texture_view`] with
    /// egui) and no accumulation until the next [`Self::restart`].
    pub fn resize(&mut self, size: (u32, u32)) {
        let (texture, view, last_reference) = viewport_targets(&self.ctx, size);
        self.size = size;
        self.texture = texture;
        self.texture_view = view;
        self.last_reference = last_reference;
        self.has_reference = false;
        self.progress = None;
        self.pacing.resized();
    }

    /// Frames (or samples per pixel) accumulated so far.
    pub fn samples(&self) -> u32 {
        self.progress.as_ref().map(|p| p.samples()).unwrap_or(0)
    }

    /// Whether there is an accumulation to show or save.
    pub fn started(&self) -> bool {
        self.progress.is_some()
    }

    /// Network evaluations per second in MRPNN mode, once measured.
    pub fn evaluations_per_second(&self) -> Option<f64> {
        match (self.mode, self.evaluations_per_frame) {
            (Mode::Mrpnn, Some(n)) if self.pacing.last_kernel_ms > 0.0 => {
                Some(n as f64 / (self.pacing.last_kernel_ms * 1e-3))
            }
            _ => None,
        }
    }

    /// Restarts accumulation with `settings`; rebuilds only what they invalidate and says what.
    pub fn restart(&mut self, settings: &RenderSettings) -> Result<String, String> {
        let t = Instant::now();
        // Dropped first, so that the new render can take over its buffers.
        self.progress = None;
        self.progress = Some(match self.mode {
            Mode::Mrpnn => Progress::Mrpnn(Box::new(
                self.renderer
                    .start_mrpnn(&self.ctx, settings, 1)
                    .map_err(|e| e.to_string())?,
            )),
            Mode::Reference => Progress::Reference(Box::new(
                self.renderer
                    .start_reference(&self.ctx, settings, 1)
                    .map_err(|e| e.to_string())?,
            )),
        });
        self.evaluations_per_frame = None;
        self.pacing.restarted();
        let rebuilt = if self.mode == Mode::Mrpnn {
            self.renderer.last_rebuild().describe()
        } else {
            "path tracer: nothing precomputed".into()
        };
        Ok(format!(
            "{rebuilt} (restart {:.0} ms)",
            t.elapsed().as_secs_f64() * 1e3
        ))
    }

    /// Advances the accumulation by this refresh's share of work (while below `target`
    /// samples; see [`crate::pacing`]) and draws it into the viewport texture.
    pub fn step(&mut self, target: u32, display: &Display) -> Result<(), String> {
        let Some(progress) = self.progress.as_mut() else {
            return Ok(());
        };
        if progress.samples() < target {
            // The window's drawing of the last refresh is the window's time, not the kernel's.
            self.ctx.wait().map_err(|e| e.to_string())?;
            let first_refresh = self.pacing.frames() == 0;
            let budget = self.pacing.refresh_started();
            let mut spent = 0.0;
            let mut bands = 0;
            while progress.samples() < target {
                let t = Instant::now();
                let frame_done = match progress {
                    Progress::Mrpnn(p) => {
                        let rows = self
                            .pacing
                            .rows_for(budget - spent, p.rows_left(), bands == 0);
                        if rows == 0 {
                            break;
                        }
                        let frames = p.frames();
                        self.renderer
                            .advance_mrpnn_rows(&self.ctx, p, rows)
                            .map_err(|e| e.to_string())?;
                        let ms = t.elapsed().as_secs_f64() * 1e3;
                        let done = p.frames() > frames;
                        self.pacing.band_done(rows, ms, done);
                        spent += ms;
                        if p.frames() == 1 && self.evaluations_per_frame.is_none() {
                            self.evaluations_per_frame = p.network_evaluations(&self.ctx).ok();
                        }
                        done
                    }
                    Progress::Reference(p) => {
                        if bands > 0 && spent + self.pacing.last_kernel_ms > budget {
                            break;
                        }
                        self.renderer
                            .advance_reference(&self.ctx, p, 1)
                            .map_err(|e| e.to_string())?;
                        let ms = t.elapsed().as_secs_f64() * 1e3;
                        self.pacing.sample_done(ms);
                        spent += ms;
                        true
                    }
                };
                bands += 1;
                if ((first_refresh || crate::pacing::ONE_FRAME_PER_REFRESH) && frame_done)
                    || spent >= budget
                {
                    break;
                }
            }
        }
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let size = self.size;
        if let Progress::Reference(p) = progress {
            enc.copy_buffer_to_buffer(
                p.mean_buffer(),
                0,
                &self.last_reference,
                0,
                size.0 as u64 * size.1 as u64 * 16,
            );
            self.has_reference = true;
        }
        let view = if self.has_reference {
            display.view
        } else {
            View::Image
        };
        self.tonemapper.encode(
            &self.ctx,
            &mut enc,
            progress.buffer(),
            &self.last_reference,
            view,
            size,
            display.exposure,
            display.tone_map,
            &self.texture_view,
        );
        self.ctx.queue.submit([enc.finish()]);
        self.pacing.refresh_ended();
        Ok(())
    }

    /// The accumulated image, read back.
    pub fn image(&self) -> Result<mrpnn_imaging::Image, String> {
        match self.progress.as_ref().ok_or("nothing rendered yet")? {
            Progress::Mrpnn(p) => p.image(&self.ctx).map_err(|e| e.to_string()),
            Progress::Reference(p) => p
                .estimate(&self.ctx)
                .map(|e| e.image)
                .map_err(|e| e.to_string()),
        }
    }
}
