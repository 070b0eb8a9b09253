//! The eframe application: the window's panels and input, driving the render session
//! (`session.rs`) with the controls (`controls.rs`) and files (`files.rs`).

use crate::Args;
use crate::controls::Look;
use crate::playback::Playback;
use crate::session::{Display, Mode, Session};
use eframe::egui;
use eframe::egui_wgpu::wgpu;
use mrpnn_imaging::ToneMap;
use mrpnn_render::display::tonemap::View;
use mrpnn_render::{GpuContext, Renderer};
use mrpnn_scene::Scene;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// The `--screenshot` flow: save after N frames, then close with an exit code.
struct Screenshot {
    requested: bool,
    result: Arc<Mutex<Option<Result<(), String>>>>,
    exit_code: Arc<Mutex<u8>>,
}

/// How many pixels the render has: a fraction of the viewport panel's, fixed or adapted to
/// hold a frame time.
pub(crate) struct Resolution {
    /// Render pixels per screen pixel, along each axis (0.1 ..= 1).
    pub(crate) scale: f32,
    /// Adapt `scale` after each restart so that a frame takes about `target_ms`.
    pub(crate) auto: bool,
    pub(crate) target_ms: f32,
    /// The viewport panel in screen pixels, at the last layout.
    panel: (u32, u32),
    /// Whether `auto` has looked at the frame time since the last restart.
    checked: bool,
}

impl Resolution {
    /// The render size for the panel (or `fixed` x `fixed`).
    fn render_size(&self, fixed: Option<u32>) -> (u32, u32) {
        match fixed {
            Some(s) => (s, s),
            None => {
                let side = |p: u32| ((p as f32 * self.scale).round() as u32).clamp(8, 4096);
                (side(self.panel.0), side(self.panel.1))
            }
        }
    }

    /// With `auto`, once per restart: rescales when a frame took more than 15% off the target
    /// (the frame time goes with the pixel count), by at most 2x per step, so that a frame
    /// dominated by fixed costs (a tiny first layout) does not throw the scale to an end.
    fn adapt(&mut self, frame_ms: f64) {
        if !self.auto || self.checked || frame_ms <= 0.0 {
            return;
        }
        self.checked = true;
        let factor = (self.target_ms as f64 / frame_ms).sqrt().clamp(0.5, 2.0) as f32;
        let want = (self.scale * factor).clamp(0.1, 1.0);
        if (want / self.scale - 1.0).abs() > 0.15 {
            self.scale = want;
        }
    }
}

pub(crate) struct App {
    pub(crate) args: Args,
    pub(crate) session: Session,
    pub(crate) resolution: Resolution,
    pub(crate) look: Look,
    pub(crate) display: Display,
    shown: crate::shown::Shown,
    pub(crate) status: String,
    /// The render restarts at the next refresh.
    pub(crate) dirty: bool,
    /// The volume sequence being shown, if the volume path has a frame pattern.
    pub(crate) playback: Option<Playback>,
    /// The in-app file browser: open while Some, showing this folder.
    pub(crate) browsing: Option<PathBuf>,
    /// A file dropped on a page, once the browser has read it (see `files.rs`).
    pub(crate) arriving: crate::files::Arriving,
    screenshot: Screenshot,
}

/// Opens the window and runs until it is closed (or the screenshot is taken).
#[cfg(not(target_arch = "wasm32"))]
/// eframe's wgpu device on `backends`: the features and limits the renderer takes
/// (`mrpnn_render::gpu::REQUIRED_FEATURES`, WebGPU's default limits).
fn wgpu_configuration(backends: wgpu::Backends) -> eframe::egui_wgpu::WgpuConfiguration {
    let mut wgpu_options = eframe::egui_wgpu::WgpuConfiguration::default();
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(ref mut cn) = wgpu_options.wgpu_setup {
        cn.instance_descriptor.backends = backends;
        cn.device_descriptor = Arc::new(|adapter: &wgpu::Adapter| wgpu::DeviceDescriptor {
            label: Some("mrpnn viewer"),
            required_features: adapter.features() & wgpu::Features::FLOAT32_FILTERABLE,
            required_limits: wgpu::Limits::default(),
            ..Default::default()
        });
    }
    wgpu_options
}

/// Opens the window and runs the viewer until it closes.
#[cfg(not(target_arch = "wasm32"))]
pub fn run(args: Args) -> Result<std::process::ExitCode, String> {
    // Fail before opening a window on what can be checked without one.
    let weights =
        mrpnn_nn::Weights::load(&mrpnn_nn::resolve_weights_path(args.weights.as_deref())?)
            .map_err(|e| e.to_string())?;
    let scene = crate::files::load_input(args.input.as_deref())?;
    let (mut playback, grid) = Playback::open(&scene.volume.path)?;
    if let Some(p) = &mut playback {
        p.playing = args.play;
    }
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: wgpu_configuration(wgpu::Backends::VULKAN),
        viewport: egui::ViewportBuilder::default()
            .with_inner_size(match args.size {
                Some(s) => [s as f32 + 340.0, (s as f32 + 90.0).max(640.0)],
                None => [1100.0, 720.0],
            })
            .with_title("mrpnn viewer"),
        ..Default::default()
    };
    let exit_code = Arc::new(Mutex::new(0u8));
    let code = exit_code.clone();
    let init_error: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
    let init_error2 = init_error.clone();
    eframe::run_native(
        "mrpnn viewer",
        options,
        Box::new(
            move |cc| match App::new(cc, args, scene, grid, playback, weights, code, None) {
                Ok(app) => Ok(Box::new(app) as Box<dyn eframe::App>),
                Err(e) => {
                    *init_error2.lock().unwrap() = Some(e.clone());
                    Err(e.into())
                }
            },
        ),
    )
    .map_err(|e| {
        init_error
            .lock()
            .unwrap()
            .clone()
            .unwrap_or_else(|| e.to_string())
    })?;
    let code = *exit_code.lock().unwrap();
    Ok(std::process::ExitCode::from(code))
}

/// The viewer for a page (`crates/web`): its options and app, on the default scene with the
/// weights `weights` (a safetensors file's bytes), rendering on the page's WebGPU device `ctx`.
/// The page cannot wait for the GPU, so the render is a fixed tenth of the panel and a frame
/// per refresh (`crate::pacing::ONE_FRAME_PER_REFRESH`).
#[cfg(target_arch = "wasm32")]
pub fn web_app(
    weights: &[u8],
    ctx: GpuContext,
) -> Result<(eframe::WebOptions, eframe::AppCreator<'static>), String> {
    use clap::Parser;
    let weights = mrpnn_nn::Weights::from_bytes(weights).map_err(|e| e.to_string())?;
    let args = Args::parse_from(["mrpnn-viewer"]);
    let scene = Scene::default_scene();
    let (playback, grid) = Playback::open(&scene.volume.path)?;
    // egui on WebGL; the renderer on the page's WebGPU device `ctx` (see `crate::shown`).
    let options = eframe::WebOptions {
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    let exit_code = Arc::new(Mutex::new(0u8));
    let creator: eframe::AppCreator<'static> = Box::new(move |cc| {
        App::new(
            cc,
            args,
            scene,
            grid,
            playback,
            weights,
            exit_code,
            Some(ctx),
        )
        .map(|app| Box::new(app) as Box<dyn eframe::App>)
        .map_err(|e| e.into())
    });
    Ok((options, creator))
}

impl App {
    #[allow(clippy::too_many_arguments)]
    fn new(
        cc: &eframe::CreationContext,
        args: Args,
        mut scene: Scene,
        grid: mrpnn_volume::Volume,
        playback: Option<Playback>,
        weights: mrpnn_nn::Weights,
        exit_code: Arc<Mutex<u8>>,
        page_ctx: Option<GpuContext>,
    ) -> Result<App, String> {
        // Natively the renderer shares eframe's wgpu device; a page brings its own (see
        // `crate::shown`).
        let ctx = match (page_ctx, cc.wgpu_render_state.as_ref()) {
            (Some(ctx), _) => ctx,
            (None, Some(rs)) => {
                GpuContext::from_device(rs.device.clone(), rs.queue.clone(), rs.adapter.get_info())
                    .map_err(|e| e.to_string())?
            }
            (None, None) => return Err("eframe did not start its wgpu renderer".into()),
        };
        let mut renderer = Renderer::new(&ctx, &weights).map_err(|e| e.to_string())?;
        renderer
            .set_volume(&ctx, &grid)
            .map_err(|e| e.to_string())?;
        let mode = if args.reference {
            Mode::Reference
        } else {
            Mode::Mrpnn
        };
        // A page cannot time its frames (`crate::pacing::ONE_FRAME_PER_REFRESH`): a fixed
        // tenth of the panel there.
        let page = crate::pacing::ONE_FRAME_PER_REFRESH;
        let resolution = Resolution {
            scale: if page { 0.1 } else { 0.5 },
            auto: !page,
            target_ms: 100.0,
            panel: (512, 512),
            checked: false,
        };
        let size = resolution.render_size(args.size);
        let session = Session::new(ctx, renderer, size, mode)?;
        let shown = match cc.wgpu_render_state.as_ref() {
            Some(rs) => crate::shown::Shown::Native(rs.renderer.write().register_native_texture(
                &rs.device,
                &session.texture_view,
                wgpu::FilterMode::Linear,
            )),
            None => crate::shown::Shown::ReadBack(crate::shown::ReadBack::new(&cc.egui_ctx)),
        };
        (scene.camera.width, scene.camera.height) = size;
        Ok(App {
            args,
            session,
            resolution,
            look: Look::new(scene),
            display: Display {
                exposure: 0.0,
                tone_map: ToneMap::AcesFitted,
                view: View::Image,
            },
            shown,
            status: String::new(),
            dirty: true,
            playback,
            browsing: None,
            arriving: Default::default(),
            screenshot: Screenshot {
                requested: false,
                result: Arc::new(Mutex::new(None)),
                exit_code,
            },
        })
    }

    /// Resizes the render to the panel and resolution scale (if not fixed by `--size`), and
    /// points egui's texture at the new viewport texture.
    fn follow_panel(&mut self, frame: &eframe::Frame) {
        let size = self.resolution.render_size(self.args.size);
        if size == self.session.size() {
            return;
        }
        self.session.resize(size);
        if let (Some(rs), crate::shown::Shown::Native(id)) =
            (frame.wgpu_render_state(), &self.shown)
        {
            rs.renderer.write().update_egui_texture_from_wgpu_texture(
                &rs.device,
                &self.session.texture_view,
                wgpu::FilterMode::Linear,
                *id,
            );
        }
        self.dirty = true;
    }

    /// Shows the sequence's next (or scrubbed-to) frame when it is due: its volume replaces
    /// the current one and the render restarts.
    fn play(&mut self) {
        let target = self.target_frames();
        let Some(p) = &mut self.playback else { return };
        if let Some(loaded) = p.poll(self.session.samples(), target) {
            let shown = loaded.and_then(|v| {
                let ctx = &self.session.ctx;
                self.session
                    .renderer
                    .set_volume(ctx, &v)
                    .map_err(|e| e.to_string())
            });
            match shown {
                Ok(()) => self.dirty = true,
                Err(e) => self.status = format!("error: {e}"),
            }
        }
    }

    /// Restarts the accumulation if anything changed, then renders this refresh's share.
    fn render_step(&mut self) -> Result<(), String> {
        if self.dirty || !self.session.started() {
            (self.look.scene.camera.width, self.look.scene.camera.height) = self.session.size();
            let settings = self.look.settings()?;
            self.status = self.session.restart(&settings)?;
            self.dirty = false;
            self.resolution.checked = false;
        }
        self.session.step(self.target_frames(), &self.display)?;
        if self.args.size.is_none() && self.session.samples() >= 1 {
            self.resolution.adapt(self.session.pacing.last_kernel_ms);
        }
        Ok(())
    }

    /// Frames to accumulate: the target, or exactly `--frames` when a screenshot waits for them
    /// (a refresh may render several frames).
    fn target_frames(&self) -> u32 {
        match self.args.screenshot {
            Some(_) => self.args.frames.min(self.args.target_spp),
            None => self.args.target_spp,
        }
    }

    fn screenshot_flow(&mut self, ui: &egui::Ui) {
        let Some(path) = self.args.screenshot.clone() else {
            return;
        };
        let frames = self.session.samples();
        let ready = match &self.playback {
            Some(p) if self.args.play => p.played >= self.args.frames,
            _ => frames >= self.target_frames(),
        };
        if !self.screenshot.requested && ready {
            self.screenshot.requested = true;
            if let Some(stem) = self.args.save_as.clone() {
                match self.save_to(&stem.to_string_lossy()) {
                    Ok(()) => eprintln!(
                        "saved {} (.exr, .png, .toml) at {frames} frames",
                        stem.display()
                    ),
                    Err(e) => {
                        eprintln!("error: saving: {e}");
                        *self.screenshot.exit_code.lock().unwrap() = 1;
                    }
                }
            }
            let result = self.screenshot.result.clone();
            ui.ctx().request_screenshot(move |image| {
                let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
                let saved =
                    image::RgbaImage::from_raw(image.size[0] as u32, image.size[1] as u32, rgba)
                        .ok_or_else(|| "bad screenshot buffer".to_string())
                        .and_then(|img| img.save(&path).map_err(|e| e.to_string()));
                *result.lock().unwrap() = Some(saved);
            });
        }
        let done = self.screenshot.result.lock().unwrap().take();
        if let Some(saved) = done {
            let mut code = 0u8;
            match saved {
                Ok(()) => {
                    eprintln!("screenshot saved after {frames} frames");
                    eprintln!("{}", self.frame_summary());
                    if let Some(p) = &self.playback {
                        eprintln!(
                            "sequence: {} frames played, {} ms per frame with its rebuilds",
                            p.played,
                            p.ms_per_frame.map_or("-".into(), |ms| format!("{ms:.0}"))
                        );
                    }
                }
                Err(e) => {
                    eprintln!("error: screenshot: {e}");
                    code = 1;
                }
            }
            if self.args.check_rebuilds && code == 0 {
                code = self.check_rebuilds();
            }
            *self.screenshot.exit_code.lock().unwrap() = code;
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// The render size and the frames' kernel and whole times since the last restart, for
    /// the log.
    fn frame_summary(&self) -> String {
        let p = &self.session.pacing;
        let (w, h) = self.session.size();
        format!(
            "frames: {w} x {h} px (scale {:.3}), over {} frames since the last restart: kernel \
             {:.1} ms, whole frame {:.1} ms ({:.2}x the kernel); the window's own refresh \
             {:.1} ms",
            self.resolution.scale,
            p.frames(),
            p.kernel_ms(),
            p.whole_frame_ms(),
            p.whole_frame_ms() / p.kernel_ms().max(1e-9),
            p.window_ms(),
        )
    }

    /// Changes g through the app's state and checks that only the phase LUT was rebuilt.
    fn check_rebuilds(&mut self) -> u8 {
        let before = self.session.renderer.rebuild_counts();
        self.look.scene.medium.g = (self.look.scene.medium.g + 0.1).min(0.95);
        self.dirty = true;
        if let Err(e) = self.render_step() {
            eprintln!("error: {e}");
            return 1;
        }
        let after = self.session.renderer.rebuild_counts();
        let (m, t, l) = (
            after.density_mips - before.density_mips,
            after.transmittance_fields - before.transmittance_fields,
            after.phase_lut - before.phase_lut,
        );
        println!(
            "g change rebuilt: density mips {m}, transmittance fields {t}, phase LUT {l} ({})",
            self.status
        );
        if (m, t, l) == (0, 0, 1) { 0 } else { 1 }
    }

    fn viewport(&mut self, ui: &mut egui::Ui) {
        let shown = match self.args.size {
            Some(s) => egui::vec2(s as f32, s as f32),
            None => {
                let avail = ui.available_size().max(egui::vec2(8.0, 8.0));
                let ppp = ui.ctx().pixels_per_point();
                self.resolution.panel = (
                    (avail.x * ppp).round() as u32,
                    (avail.y * ppp).round() as u32,
                );
                avail
            }
        };
        let response =
            ui.add(egui::Image::new((self.shown.id(), shown)).sense(egui::Sense::drag()));
        let delta = response.drag_delta();
        let pan =
            ui.input(|i| i.modifiers.shift) || response.dragged_by(egui::PointerButton::Secondary);
        let orbit = &mut self.look.orbit;
        if delta != egui::Vec2::ZERO && pan {
            let (yaw, k) = (orbit.yaw, 0.002 * orbit.distance);
            let right = [yaw.cos(), 0.0, -yaw.sin()];
            let look = &mut self.look.scene.camera.look_at;
            for a in 0..3 {
                look[a] -= delta.x * k * right[a];
            }
            look[1] += delta.y * k;
            self.dirty = true;
        } else if delta != egui::Vec2::ZERO {
            orbit.yaw -= delta.x * 0.01;
            orbit.pitch = (orbit.pitch + delta.y * 0.01).clamp(-1.5, 1.5);
            self.dirty = true;
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                let orbit = &mut self.look.orbit;
                orbit.distance = (orbit.distance * (1.0 - scroll * 0.002)).clamp(0.3, 20.0);
                self.dirty = true;
            }
        }
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if ui.input(|i| i.key_pressed(egui::Key::R)) {
            self.toggle_mode();
        }
        let dropped = ui.input(|i| i.raw.dropped_files.first().cloned());
        if let Some(file) = dropped {
            self.receive(file);
        }
        let arrived = self
            .arriving
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if let Some((name, bytes)) = arrived {
            self.status = match bytes.and_then(|b| self.open_bytes(&name, &b)) {
                Ok(()) => format!("opened {name}"),
                Err(e) => format!("could not open {name}: {e}"),
            };
        }
        if self.receiving() {
            ui.ctx().request_repaint();
        }
        self.follow_panel(frame);
        self.play();
        if let Err(e) = self.render_step() {
            self.status = format!("error: {e}");
        }
        if let crate::shown::Shown::ReadBack(r) = &mut self.shown {
            let d = &self.display;
            let drawn = (
                self.session.samples(),
                self.session.size(),
                d.exposure.to_bits(),
                d.tone_map,
                d.view,
            );
            r.update(&self.session.ctx, &self.session.texture, drawn);
            if r.waiting() {
                ui.ctx().request_repaint();
            }
        }
        egui::Panel::left("controls")
            .resizable(false)
            .show(ui, |ui| self.controls(ui));
        egui::Panel::bottom("status")
            .resizable(false)
            .show(ui, |ui| {
                let s = &self.session;
                let (w, h) = s.size();
                // One line whatever its length: a wrapping status would change the viewport's
                // height, and so the render's size, at every restart.
                ui.add(
                    egui::Label::new(format!(
                        "{} | {:?} | {w} x {h} px | {}/{} frames | kernel {:.1} ms, frame \
                         {:.1} ms{} | {}",
                        // A page's WebGPU adapter has no name to give.
                        match s.ctx.adapter_info.name.as_str() {
                            "" => "WebGPU",
                            name => name,
                        },
                        s.mode,
                        s.samples(),
                        self.args.target_spp,
                        s.pacing.kernel_ms(),
                        s.pacing.whole_frame_ms(),
                        s.evaluations_per_second()
                            .map(|e| format!(" | {e:.0} network evals/s"))
                            .unwrap_or_default(),
                        self.status
                    ))
                    .truncate(),
                );
            });
        egui::CentralPanel::default_margins().show(ui, |ui| self.viewport(ui));
        self.file_browser(&ui.ctx().clone());
        self.screenshot_flow(ui);
        let accumulating = self.session.samples() < self.target_frames();
        let playing = self.playback.as_ref().is_some_and(|p| p.playing);
        if accumulating || playing || self.dirty || self.args.screenshot.is_some() {
            ui.ctx().request_repaint();
        }
    }
}
