//! The eframe application: the window's panels and input, driving the render session
//! (`session.rs`) with the controls (`controls.rs`) and files (`files.rs`).

use crate::Args;
use crate::controls::Look;
use crate::session::{Display, Mode, Session};
use eframe::egui;
use eframe::egui_wgpu::wgpu;
use mrpnn_imaging::ToneMap;
use mrpnn_render::passes::tonemap::View;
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

pub(crate) struct App {
    pub(crate) args: Args,
    pub(crate) session: Session,
    pub(crate) look: Look,
    pub(crate) display: Display,
    texture_id: egui::TextureId,
    pub(crate) status: String,
    /// The render restarts at the next refresh.
    pub(crate) dirty: bool,
    /// The in-app file browser: open while Some, showing this folder.
    pub(crate) browsing: Option<PathBuf>,
    screenshot: Screenshot,
}

/// Opens the window and runs until it is closed (or the screenshot is taken).
pub fn run(args: Args) -> Result<std::process::ExitCode, String> {
    // Fail before opening a window on what can be checked without one.
    let weights =
        mrpnn_nn::Weights::load(&mrpnn_nn::resolve_weights_path(args.weights.as_deref())?)
            .map_err(|e| e.to_string())?;
    let scene = crate::files::load_input(args.input.as_deref())?;
    let grid = mrpnn_volume::load_source(&scene.volume.path).map_err(|e| e.to_string())?;

    let mut wgpu_options = eframe::egui_wgpu::WgpuConfiguration::default();
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(ref mut cn) = wgpu_options.wgpu_setup {
        cn.instance_descriptor.backends = wgpu::Backends::VULKAN;
        cn.device_descriptor = Arc::new(|adapter: &wgpu::Adapter| wgpu::DeviceDescriptor {
            label: Some("mrpnn viewer"),
            required_features: adapter.features() & wgpu::Features::FLOAT32_FILTERABLE,
            required_limits: wgpu::Limits::default(),
            ..Default::default()
        });
    }
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        wgpu_options,
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([
                args.size as f32 + 340.0,
                (args.size as f32 + 90.0).max(640.0),
            ])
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
            move |cc| match App::new(cc, args, scene, grid, weights, code) {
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

impl App {
    fn new(
        cc: &eframe::CreationContext,
        args: Args,
        mut scene: Scene,
        grid: mrpnn_volume::DenseGrid,
        weights: mrpnn_nn::Weights,
        exit_code: Arc<Mutex<u8>>,
    ) -> Result<App, String> {
        let rs = cc
            .wgpu_render_state
            .as_ref()
            .ok_or("eframe did not start its wgpu renderer")?;
        let ctx =
            GpuContext::from_device(rs.device.clone(), rs.queue.clone(), rs.adapter.get_info())
                .map_err(|e| e.to_string())?;
        let mut renderer = Renderer::new(&ctx, &weights).map_err(|e| e.to_string())?;
        renderer
            .set_volume(&ctx, &grid)
            .map_err(|e| e.to_string())?;
        let mode = if args.reference {
            Mode::Reference
        } else {
            Mode::Mrpnn
        };
        let session = Session::new(ctx, renderer, args.size, mode)?;
        let texture_id = rs.renderer.write().register_native_texture(
            &rs.device,
            &session.texture_view,
            wgpu::FilterMode::Linear,
        );
        scene.camera.width = args.size;
        scene.camera.height = args.size;
        Ok(App {
            args,
            session,
            look: Look::new(scene),
            display: Display {
                exposure: 0.0,
                tone_map: ToneMap::AcesFitted,
                view: View::Image,
            },
            texture_id,
            status: String::new(),
            dirty: true,
            browsing: None,
            screenshot: Screenshot {
                requested: false,
                result: Arc::new(Mutex::new(None)),
                exit_code,
            },
        })
    }

    /// Restarts the accumulation if anything changed, then renders this refresh's share.
    fn render_step(&mut self) -> Result<(), String> {
        if self.dirty || !self.session.started() {
            let settings = self.look.settings()?;
            self.status = self.session.restart(&settings)?;
            self.dirty = false;
        }
        self.session.step(self.args.target_spp, &self.display)
    }

    fn screenshot_flow(&mut self, ui: &egui::Ui) {
        let Some(path) = self.args.screenshot.clone() else {
            return;
        };
        let frames = self.session.samples();
        if !self.screenshot.requested && frames >= self.args.frames.min(self.args.target_spp) {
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
                Ok(()) => eprintln!("screenshot saved after {frames} frames"),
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
        let size = self.args.size as f32;
        let response = ui.add(
            egui::Image::new((self.texture_id, egui::vec2(size, size))).sense(egui::Sense::drag()),
        );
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
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if ui.input(|i| i.key_pressed(egui::Key::R)) {
            self.toggle_mode();
        }
        let dropped: Vec<PathBuf> = ui.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if let Some(path) = dropped.first() {
            self.status = match self.open(path) {
                Ok(()) => format!("opened {}", path.display()),
                Err(e) => format!("could not open {}: {e}", path.display()),
            };
        }
        if let Err(e) = self.render_step() {
            self.status = format!("error: {e}");
        }
        egui::Panel::left("controls")
            .resizable(false)
            .show(ui, |ui| self.controls(ui));
        egui::Panel::bottom("status")
            .resizable(false)
            .show(ui, |ui| {
                let s = &self.session;
                ui.label(format!(
                    "{} | {:?} | {}/{} frames | {:.1} ms/frame{} | {}",
                    s.ctx.adapter_info.name,
                    s.mode,
                    s.samples(),
                    self.args.target_spp,
                    s.last_frame_ms,
                    s.evaluations_per_second()
                        .map(|e| format!(" | {e:.0} network evals/s"))
                        .unwrap_or_default(),
                    self.status
                ));
            });
        egui::CentralPanel::default_margins().show(ui, |ui| self.viewport(ui));
        self.file_browser(&ui.ctx().clone());
        self.screenshot_flow(ui);
        let accumulating = self.session.samples() < self.args.target_spp;
        if accumulating || self.dirty || self.args.screenshot.is_some() {
            ui.ctx().request_repaint();
        }
    }
}
