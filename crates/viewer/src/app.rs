//! The eframe application: state, UI, progressive rendering into a texture shown by egui.

use crate::Args;
use eframe::egui;
use eframe::egui_wgpu::wgpu;
use mrpnn_imaging::ToneMap;
use mrpnn_render::passes::tonemap::{Tonemapper, View};
use mrpnn_render::{GpuContext, MrpnnProgress, PathTraceProgress, RenderSettings, Renderer};
use mrpnn_scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Which renderer fills the view.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    Mrpnn,
    Reference,
}

enum Progress {
    Mrpnn(MrpnnProgress),
    Reference(PathTraceProgress),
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

/// Orbit camera around the look-at point.
#[derive(Clone, Copy, PartialEq, Debug)]
struct Orbit {
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl Orbit {
    fn from_scene(scene: &Scene) -> Orbit {
        let c = &scene.camera;
        let d = [0, 1, 2].map(|a| c.position[a] - c.look_at[a]);
        let distance = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        Orbit {
            yaw: d[0].atan2(d[2]),
            pitch: (d[1] / distance).clamp(-1.0, 1.0).asin(),
            distance,
        }
    }
    fn apply(&self, scene: &mut Scene) {
        let c = &mut scene.camera;
        let (cp, sp) = (self.pitch.cos(), self.pitch.sin());
        c.position = [
            c.look_at[0] + self.distance * cp * self.yaw.sin(),
            c.look_at[1] + self.distance * sp,
            c.look_at[2] + self.distance * cp * self.yaw.cos(),
        ];
        c.up = [0.0, 1.0, 0.0];
    }
}

struct App {
    args: Args,
    ctx: GpuContext,
    renderer: Renderer,
    tonemapper: Tonemapper,
    scene: Scene,
    initial_scene: Scene,
    orbit: Orbit,
    albedo_locked: bool,
    sun_azimuth: f32,
    sun_elevation: f32,
    exposure: f32,
    tone_map: ToneMap,
    mode: Mode,
    progress: Option<Progress>,
    // Owns the viewport texture that `texture_view` and egui's `texture_id` refer to.
    _texture: wgpu::Texture,
    texture_view: wgpu::TextureView,
    texture_id: egui::TextureId,
    status: String,
    // The last reference image (copied from the path tracer while it runs), for the split and
    // difference views.
    last_reference: wgpu::Buffer,
    has_reference: bool,
    view: View,
    // Rows of an MRPNN frame rendered per UI refresh, adapted to keep refreshes near 50 ms.
    rows_per_refresh: u32,
    // Network evaluations per MRPNN frame (read back once per restart).
    evaluations_per_frame: Option<u64>,
    last_frame_ms: f64,
    dirty: bool,
    // The in-app file browser: open while Some, showing this folder.
    browsing: Option<PathBuf>,
    screenshot_requested: bool,
    screenshot_result: Arc<Mutex<Option<Result<(), String>>>>,
    exit_code: Arc<Mutex<u8>>,
}

fn load_input(input: Option<&Path>) -> Result<Scene, String> {
    let mut scene = Scene::default_scene();
    if let Some(p) = input {
        let is_scene = p.extension().and_then(|e| e.to_str()) == Some("toml");
        if is_scene {
            scene = Scene::load(p).map_err(|e| e.to_string())?;
        } else {
            scene.volume.path = p.to_string_lossy().into_owned();
        }
    }
    Ok(scene)
}

/// Opens the window and runs until it is closed (or the screenshot is taken).
pub fn run(args: Args) -> Result<std::process::ExitCode, String> {
    // Fail before opening a window on what can be checked without one.
    let weights =
        mrpnn_nn::Weights::load(&mrpnn_nn::resolve_weights_path(args.weights.as_deref())?)
            .map_err(|e| e.to_string())?;
    let scene = load_input(args.input.as_deref())?;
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
        scene: Scene,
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
        let tonemapper = Tonemapper::new(&ctx).map_err(|e| e.to_string())?;
        let size = args.size;
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewport"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let texture_view = texture.create_view(&Default::default());
        let texture_id = rs.renderer.write().register_native_texture(
            &rs.device,
            &texture_view,
            wgpu::FilterMode::Linear,
        );
        let l = scene.sun.direction;
        let mut scene = scene;
        scene.camera.width = size;
        scene.camera.height = size;
        let last_reference = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("last reference"),
            size: size as u64 * size as u64 * 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(App {
            mode: if args.reference {
                Mode::Reference
            } else {
                Mode::Mrpnn
            },
            args,
            ctx,
            renderer,
            tonemapper,
            orbit: Orbit::from_scene(&scene),
            initial_scene: scene.clone(),
            albedo_locked: scene
                .medium
                .albedo
                .iter()
                .all(|a| *a == scene.medium.albedo[0]),
            sun_azimuth: l[0].atan2(l[2]).to_degrees(),
            sun_elevation: l[1].clamp(-1.0, 1.0).asin().to_degrees(),
            scene,
            exposure: 0.0,
            tone_map: ToneMap::AcesFitted,
            progress: None,
            _texture: texture,
            texture_view,
            texture_id,
            status: String::new(),
            last_reference,
            has_reference: false,
            view: View::Image,
            evaluations_per_frame: None,
            rows_per_refresh: 8,
            last_frame_ms: 0.0,
            dirty: true,
            browsing: None,
            screenshot_requested: false,
            screenshot_result: Arc::new(Mutex::new(None)),
            exit_code,
        })
    }

    fn settings(&self) -> Result<RenderSettings, String> {
        let mut scene = self.scene.clone();
        self.orbit.apply(&mut scene);
        let (az, el) = (
            self.sun_azimuth.to_radians(),
            self.sun_elevation.to_radians(),
        );
        scene.sun.direction = [el.cos() * az.sin(), el.sin(), el.cos() * az.cos()];
        scene.validate().map_err(|e| e.to_string())?;
        Ok(RenderSettings::from_scene(&scene))
    }

    /// Restarts accumulation with the current settings; rebuilds only what they invalidate.
    fn restart(&mut self) -> Result<(), String> {
        let settings = self.settings()?;
        let t = Instant::now();
        self.progress = Some(match self.mode {
            Mode::Mrpnn => Progress::Mrpnn(
                self.renderer
                    .start_mrpnn(&self.ctx, &settings, 1)
                    .map_err(|e| e.to_string())?,
            ),
            Mode::Reference => Progress::Reference(
                self.renderer
                    .start_reference(&self.ctx, &settings, 1)
                    .map_err(|e| e.to_string())?,
            ),
        });
        let rebuilt = if self.mode == Mode::Mrpnn {
            self.renderer.last_rebuild().describe()
        } else {
            "path tracer: nothing precomputed".into()
        };
        self.status = format!(
            "{rebuilt} (restart {:.0} ms)",
            t.elapsed().as_secs_f64() * 1e3
        );
        self.dirty = false;
        Ok(())
    }

    fn render_step(&mut self) -> Result<(), String> {
        if self.dirty || self.progress.is_none() {
            self.restart()?;
        }
        let Some(progress) = self.progress.as_mut() else {
            return Ok(());
        };
        if progress.samples() < self.args.target_spp {
            let t = Instant::now();
            let size = self.args.size;
            match progress {
                // A band of rows per refresh, sized to about 50 ms, so the UI stays responsive
                // on slow adapters; changes restart at the next refresh.
                Progress::Mrpnn(p) => {
                    let rows = self.rows_per_refresh;
                    self.renderer
                        .advance_mrpnn_rows(&self.ctx, p, rows)
                        .map_err(|e| e.to_string())?;
                    let ms = t.elapsed().as_secs_f64() * 1e3;
                    self.last_frame_ms = ms * size as f64 / rows as f64;
                    let next = (rows as f64 * 50.0 / ms.max(1.0)).round() as u32;
                    self.rows_per_refresh = next.clamp(1, size);
                    if p.frames() == 1 && self.evaluations_per_frame.is_none() {
                        self.evaluations_per_frame = p.network_evaluations(&self.ctx).ok();
                    }
                }
                Progress::Reference(p) => {
                    self.renderer
                        .advance_reference(&self.ctx, p, 1)
                        .map_err(|e| e.to_string())?;
                    self.last_frame_ms = t.elapsed().as_secs_f64() * 1e3;
                }
            }
        }
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let size = self.args.size;
        if let Progress::Reference(p) = progress {
            enc.copy_buffer_to_buffer(
                p.mean_buffer(),
                0,
                &self.last_reference,
                0,
                size as u64 * size as u64 * 16,
            );
            self.has_reference = true;
        }
        let view = if self.has_reference {
            self.view
        } else {
            View::Image
        };
        self.tonemapper.encode(
            &self.ctx,
            &mut enc,
            progress.buffer(),
            &self.last_reference,
            view,
            (size, size),
            self.exposure,
            self.tone_map,
            &self.texture_view,
        );
        self.ctx.queue.submit([enc.finish()]);
        Ok(())
    }

    fn write_image(&self, stem: &str) -> Result<(), String> {
        let image = match self.progress.as_ref().ok_or("nothing rendered yet")? {
            Progress::Mrpnn(p) => p.image(&self.ctx).map_err(|e| e.to_string())?,
            Progress::Reference(p) => p.estimate(&self.ctx).map_err(|e| e.to_string())?.image,
        };
        image
            .write_exr(Path::new(&format!("{stem}.exr")))
            .map_err(|e| e.to_string())?;
        image
            .write_png(
                Path::new(&format!("{stem}.png")),
                self.tone_map,
                self.exposure,
            )
            .map_err(|e| e.to_string())
    }

    /// The current settings as a scene that `mrpnn render` reproduces.
    fn write_scene(&self, stem: &str) -> Result<(), String> {
        let mut scene = self.scene.clone();
        self.orbit.apply(&mut scene);
        scene.sun.direction = self.settings()?.sun_direction;
        std::fs::write(format!("{stem}.toml"), scene.to_toml()).map_err(|e| e.to_string())
    }

    fn save_to(&self, stem: &str) -> Result<(), String> {
        for ext in ["exr", "png", "toml"] {
            if Path::new(&format!("{stem}.{ext}")).exists() {
                return Err(format!("{stem}.{ext} exists; not overwriting it"));
            }
        }
        self.write_image(stem)?;
        self.write_scene(stem)
    }

    fn save_image(&self) -> Result<String, String> {
        let stem = free_stem("mrpnn-view", &["exr", "png"]);
        self.write_image(&stem)?;
        Ok(format!("saved {stem}.exr and {stem}.png"))
    }

    fn save_scene(&self) -> Result<String, String> {
        let stem = free_stem("mrpnn-view", &["toml"]);
        self.write_scene(&stem)?;
        Ok(format!("saved {stem}.toml"))
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let mut changed = false;
        ui.heading("Medium");
        changed |= ui
            .add(egui::Slider::new(&mut self.scene.medium.g, -0.95..=0.95).text("g"))
            .changed();
        ui.checkbox(&mut self.albedo_locked, "lock albedo channels");
        for (c, name) in ["albedo R", "albedo G", "albedo B"].iter().enumerate() {
            if ui
                .add(egui::Slider::new(&mut self.scene.medium.albedo[c], 0.0..=1.0).text(*name))
                .changed()
            {
                changed = true;
                if self.albedo_locked {
                    let v = self.scene.medium.albedo[c];
                    self.scene.medium.albedo = [v; 3];
                }
            }
        }
        // The range the shipped weights were trained on (assets/weights/README.md); a scene
        // file may still set any positive value.
        changed |= ui
            .add(
                egui::Slider::new(&mut self.scene.volume.density_scale, 0.5..=512.0)
                    .logarithmic(true)
                    .text("density scale"),
            )
            .changed();
        ui.heading("Light");
        changed |= ui
            .add(egui::Slider::new(&mut self.sun_azimuth, -180.0..=180.0).text("sun azimuth (deg)"))
            .changed();
        changed |= ui
            .add(
                egui::Slider::new(&mut self.sun_elevation, -89.0..=89.0)
                    .text("sun elevation (deg)"),
            )
            .changed();
        let mut intensity = self.scene.sun.intensity.iter().cloned().fold(0.0, f32::max);
        let mut colour = self
            .scene
            .sun
            .intensity
            .map(|c| if intensity > 0.0 { c / intensity } else { 1.0 });
        let mut light_changed = ui
            .add(egui::Slider::new(&mut intensity, 0.0..=20.0).text("sun intensity"))
            .changed();
        light_changed |= ui.color_edit_button_rgb(&mut colour).changed();
        if light_changed {
            self.scene.sun.intensity = colour.map(|c| c * intensity);
            changed = true;
        }
        changed |= ui
            .horizontal(|ui| {
                ui.label("sky radiance");
                ui.color_edit_button_rgb(&mut self.scene.sky.radiance)
                    .changed()
            })
            .inner;
        ui.heading("Display");
        let display_changed = ui
            .add(egui::Slider::new(&mut self.exposure, -6.0..=6.0).text("exposure (stops)"))
            .changed()
            | ui.radio_value(&mut self.tone_map, ToneMap::AcesFitted, "ACES fitted")
                .changed()
            | ui.radio_value(&mut self.tone_map, ToneMap::Clamp, "clamp")
                .changed();
        let _ = display_changed; // display changes re-run only the tone map, every frame
        ui.add_enabled_ui(self.has_reference, |ui| {
            ui.horizontal(|ui| {
                ui.radio_value(&mut self.view, View::Image, "image");
                ui.radio_value(&mut self.view, View::Split, "split vs reference");
                ui.radio_value(&mut self.view, View::Difference, "difference");
            })
        })
        .response
        .on_disabled_hover_text("render the reference (R) once to compare against it");
        ui.heading("View");
        ui.horizontal(|ui| {
            let label = if self.mode == Mode::Mrpnn {
                "show reference (R)"
            } else {
                "show MRPNN (R)"
            };
            if ui.button(label).clicked() {
                self.toggle_mode();
            }
            if ui.button("reset camera").clicked() {
                self.scene.camera = self.initial_scene.camera.clone();
                self.orbit = Orbit::from_scene(&self.initial_scene);
                changed = true;
            }
        });
        ui.horizontal(|ui| {
            if ui.button("open file...").clicked() {
                self.browsing =
                    Some(std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")));
            }
            if ui.button("save image").clicked() {
                self.status = self
                    .save_image()
                    .unwrap_or_else(|e| format!("save failed: {e}"));
            }
            if ui.button("save scene").clicked() {
                self.status = self
                    .save_scene()
                    .unwrap_or_else(|e| format!("save failed: {e}"));
            }
        });
        if changed {
            self.dirty = true;
        }
    }

    /// Opens a dropped scene or volume file; a bad file leaves the current scene as it was.
    fn open(&mut self, path: &Path) -> Result<(), String> {
        let mut scene = load_input(Some(path))?;
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            // A volume alone keeps the current lighting, medium and camera.
            let volume = scene.volume.path.clone();
            scene = self.scene.clone();
            scene.volume.path = volume;
        }
        let grid = mrpnn_volume::load_source(&scene.volume.path).map_err(|e| e.to_string())?;
        self.renderer
            .set_volume(&self.ctx, &grid)
            .map_err(|e| e.to_string())?;
        scene.camera.width = self.args.size;
        scene.camera.height = self.args.size;
        self.orbit = Orbit::from_scene(&scene);
        self.initial_scene = scene.clone();
        self.scene = scene;
        self.dirty = true;
        Ok(())
    }

    /// A small file browser (folders and openable files of one folder) in a window.
    fn file_browser(&mut self, ctx: &egui::Context) {
        let Some(dir) = self.browsing.clone() else {
            return;
        };
        let mut open = true;
        let mut chosen: Option<PathBuf> = None;
        let mut next_dir: Option<PathBuf> = None;
        egui::Window::new("Open a scene or volume")
            .open(&mut open)
            .default_size([420.0, 360.0])
            .show(ctx, |ui| {
                ui.label(dir.display().to_string());
                if ui.button("..").clicked() {
                    next_dir = dir.parent().map(Path::to_path_buf);
                }
                let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
                    .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
                    .unwrap_or_default();
                entries.sort();
                egui::ScrollArea::vertical().show(ui, |ui| {
                    for path in entries {
                        let name = path
                            .file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        let openable = path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                            matches!(
                                e.to_ascii_lowercase().as_str(),
                                "toml" | "vdb" | "vol" | "bin" | "raw" | "json"
                            )
                        });
                        if path.is_dir() {
                            if ui.button(format!("{name}/")).clicked() {
                                next_dir = Some(path.clone());
                            }
                        } else if openable && ui.button(name).clicked() {
                            chosen = Some(path.clone());
                        }
                    }
                });
            });
        if let Some(d) = next_dir {
            self.browsing = Some(d);
        }
        if let Some(path) = chosen {
            self.browsing = None;
            self.status = match self.open(&path) {
                Ok(()) => format!("opened {}", path.display()),
                Err(e) => format!("could not open {}: {e}", path.display()),
            };
        }
        if !open {
            self.browsing = None;
        }
    }

    fn toggle_mode(&mut self) {
        self.mode = if self.mode == Mode::Mrpnn {
            Mode::Reference
        } else {
            Mode::Mrpnn
        };
        self.dirty = true;
    }

    fn screenshot_flow(&mut self, ui: &egui::Ui) {
        let Some(path) = self.args.screenshot.clone() else {
            return;
        };
        let frames = self.progress.as_ref().map(|p| p.samples()).unwrap_or(0);
        if !self.screenshot_requested && frames >= self.args.frames.min(self.args.target_spp) {
            self.screenshot_requested = true;
            if let Some(stem) = self.args.save_as.clone() {
                match self.save_to(&stem.to_string_lossy()) {
                    Ok(()) => eprintln!(
                        "saved {} (.exr, .png, .toml) at {frames} frames",
                        stem.display()
                    ),
                    Err(e) => {
                        eprintln!("error: saving: {e}");
                        *self.exit_code.lock().unwrap() = 1;
                    }
                }
            }
            let result = self.screenshot_result.clone();
            ui.ctx().request_screenshot(move |image| {
                let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
                let saved =
                    image::RgbaImage::from_raw(image.size[0] as u32, image.size[1] as u32, rgba)
                        .ok_or_else(|| "bad screenshot buffer".to_string())
                        .and_then(|img| img.save(&path).map_err(|e| e.to_string()));
                *result.lock().unwrap() = Some(saved);
            });
        }
        let done = self.screenshot_result.lock().unwrap().take();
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
            *self.exit_code.lock().unwrap() = code;
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Changes g through the app's state and checks that only the phase LUT was rebuilt.
    fn check_rebuilds(&mut self) -> u8 {
        let before = self.renderer.rebuild_counts();
        self.scene.medium.g = (self.scene.medium.g + 0.1).min(0.95);
        self.dirty = true;
        if let Err(e) = self.render_step() {
            eprintln!("error: {e}");
            return 1;
        }
        let after = self.renderer.rebuild_counts();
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
}

/// `base`, or `base-2`, `base-3`...: the first stem with none of `exts` taken (never overwrite).
fn free_stem(base: &str, exts: &[&str]) -> String {
    (1..)
        .map(|i| {
            if i == 1 {
                base.to_string()
            } else {
                format!("{base}-{i}")
            }
        })
        .find(|stem| {
            exts.iter()
                .all(|e| !Path::new(&format!("{stem}.{e}")).exists())
        })
        .expect("some name is free")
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
                let samples = self.progress.as_ref().map(|p| p.samples()).unwrap_or(0);
                ui.label(format!(
                    "{} | {:?} | {samples}/{} frames | {:.1} ms/frame{} | {}",
                    self.ctx.adapter_info.name,
                    self.mode,
                    self.args.target_spp,
                    self.last_frame_ms,
                    match (self.mode, self.evaluations_per_frame) {
                        (Mode::Mrpnn, Some(n)) if self.last_frame_ms > 0.0 => format!(
                            " | {:.0} network evals/s",
                            n as f64 / (self.last_frame_ms * 1e-3)
                        ),
                        _ => String::new(),
                    },
                    self.status
                ));
            });
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let size = self.args.size as f32;
            let response = ui.add(
                egui::Image::new((self.texture_id, egui::vec2(size, size)))
                    .sense(egui::Sense::drag()),
            );
            let delta = response.drag_delta();
            let pan = ui.input(|i| i.modifiers.shift)
                || response.dragged_by(egui::PointerButton::Secondary);
            if delta != egui::Vec2::ZERO && pan {
                let (yaw, k) = (self.orbit.yaw, 0.002 * self.orbit.distance);
                let right = [yaw.cos(), 0.0, -yaw.sin()];
                let look = &mut self.scene.camera.look_at;
                for a in 0..3 {
                    look[a] -= delta.x * k * right[a];
                }
                look[1] += delta.y * k;
                self.dirty = true;
            } else if delta != egui::Vec2::ZERO {
                self.orbit.yaw -= delta.x * 0.01;
                self.orbit.pitch = (self.orbit.pitch + delta.y * 0.01).clamp(-1.5, 1.5);
                self.dirty = true;
            }
            if response.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    self.orbit.distance =
                        (self.orbit.distance * (1.0 - scroll * 0.002)).clamp(0.3, 20.0);
                    self.dirty = true;
                }
            }
        });
        self.file_browser(&ui.ctx().clone());
        self.screenshot_flow(ui);
        let accumulating = self
            .progress
            .as_ref()
            .is_some_and(|p| p.samples() < self.args.target_spp);
        if accumulating || self.dirty || self.args.screenshot.is_some() {
            ui.ctx().request_repaint();
        }
    }
}
