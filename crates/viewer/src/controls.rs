//! The controls panel and the scene it edits: medium, light, display and view, the orbit camera.

use crate::app::App;
use crate::session::Mode;
use eframe::egui;
use mrpnn_imaging::ToneMap;
use mrpnn_render::RenderSettings;
use mrpnn_render::display::tonemap::View;
use mrpnn_scene::Scene;
use std::path::PathBuf;

/// Orbit camera around the look-at point.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Orbit {
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

impl Orbit {
    pub fn from_scene(scene: &Scene) -> Orbit {
        let c = &scene.camera;
        let d = [0, 1, 2].map(|a| c.position[a] - c.look_at[a]);
        let distance = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        Orbit {
            yaw: d[0].atan2(d[2]),
            pitch: (d[1] / distance).clamp(-1.0, 1.0).asin(),
            distance,
        }
    }

    pub fn apply(&self, scene: &mut Scene) {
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

/// What the sliders edit: the scene, with the camera as an orbit and the sun as two angles.
#[derive(Clone, Debug)]
pub struct Look {
    pub scene: Scene,
    /// The scene as opened (for "reset camera").
    pub initial_scene: Scene,
    pub orbit: Orbit,
    pub albedo_locked: bool,
    /// Degrees.
    pub sun_azimuth: f32,
    /// Degrees.
    pub sun_elevation: f32,
}

impl Look {
    /// The sliders' state for `scene`.
    pub fn new(scene: Scene) -> Look {
        let l = scene.sun.direction;
        Look {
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
        }
    }

    /// The scene as the sliders set it (camera from the orbit, sun from its angles).
    pub fn current_scene(&self) -> Scene {
        let mut scene = self.scene.clone();
        self.orbit.apply(&mut scene);
        let (az, el) = (
            self.sun_azimuth.to_radians(),
            self.sun_elevation.to_radians(),
        );
        scene.sun.direction = [el.cos() * az.sin(), el.sin(), el.cos() * az.cos()];
        scene
    }

    /// The render settings of [`Self::current_scene`], validated.
    pub fn settings(&self) -> Result<RenderSettings, String> {
        let scene = self.current_scene();
        scene.validate().map_err(|e| e.to_string())?;
        Ok(RenderSettings::from_scene(&scene))
    }
}

impl App {
    /// The controls panel; a change marks the render dirty.
    pub(crate) fn controls(&mut self, ui: &mut egui::Ui) {
        if let Some(p) = &mut self.playback {
            p.ui(ui);
            ui.separator();
        }
        let look = &mut self.look;
        let mut changed = false;
        ui.heading("Medium");
        changed |= ui
            .add(egui::Slider::new(&mut look.scene.medium.g, -0.95..=0.95).text("g"))
            .changed();
        ui.checkbox(&mut look.albedo_locked, "lock albedo channels");
        for (c, name) in ["albedo R", "albedo G", "albedo B"].iter().enumerate() {
            if ui
                .add(egui::Slider::new(&mut look.scene.medium.albedo[c], 0.0..=1.0).text(*name))
                .changed()
            {
                changed = true;
                if look.albedo_locked {
                    let v = look.scene.medium.albedo[c];
                    look.scene.medium.albedo = [v; 3];
                }
            }
        }
        // The range the shipped weights were trained on (assets/weights/README.md); a scene
        // file may still set any positive value.
        changed |= ui
            .add(
                egui::Slider::new(&mut look.scene.volume.density_scale, 0.5..=512.0)
                    .logarithmic(true)
                    .text("density scale"),
            )
            .changed();
        ui.heading("Light");
        changed |= ui
            .add(egui::Slider::new(&mut look.sun_azimuth, -180.0..=180.0).text("sun azimuth (deg)"))
            .changed();
        changed |= ui
            .add(
                egui::Slider::new(&mut look.sun_elevation, -89.0..=89.0)
                    .text("sun elevation (deg)"),
            )
            .changed();
        let mut intensity = look.scene.sun.intensity.iter().cloned().fold(0.0, f32::max);
        let mut colour = look
            .scene
            .sun
            .intensity
            .map(|c| if intensity > 0.0 { c / intensity } else { 1.0 });
        let mut light_changed = ui
            .add(egui::Slider::new(&mut intensity, 0.0..=20.0).text("sun intensity"))
            .changed();
        light_changed |= ui.color_edit_button_rgb(&mut colour).changed();
        if light_changed {
            look.scene.sun.intensity = colour.map(|c| c * intensity);
            changed = true;
        }
        changed |= sky_controls(ui, &mut look.scene.sky);
        // Display changes re-run only the tone map, every refresh.
        ui.heading("Display");
        let display = &mut self.display;
        ui.add(egui::Slider::new(&mut display.exposure, -6.0..=6.0).text("exposure (stops)"));
        ui.radio_value(&mut display.tone_map, ToneMap::AcesFitted, "ACES fitted");
        ui.radio_value(&mut display.tone_map, ToneMap::Clamp, "clamp");
        ui.add_enabled_ui(self.session.has_reference, |ui| {
            ui.horizontal(|ui| {
                ui.radio_value(&mut display.view, View::Image, "image");
                ui.radio_value(&mut display.view, View::Split, "split vs reference");
                ui.radio_value(&mut display.view, View::Difference, "difference");
            })
        })
        .response
        .on_disabled_hover_text("render the reference (R) once to compare against it");
        if self.args.size.is_none() {
            ui.heading("Resolution");
            let r = &mut self.resolution;
            ui.add_enabled(
                !r.auto,
                egui::Slider::new(&mut r.scale, 0.1..=1.0).text("scale (of the panel)"),
            );
            ui.checkbox(&mut r.auto, "automatic: hold a frame time");
            ui.add_enabled(
                r.auto,
                egui::Slider::new(&mut r.target_ms, 10.0..=1000.0)
                    .logarithmic(true)
                    .text("target ms/frame"),
            );
        }
        ui.heading("View");
        ui.horizontal(|ui| {
            let label = if self.session.mode == Mode::Mrpnn {
                "show reference (R)"
            } else {
                "show MRPNN (R)"
            };
            if ui.button(label).clicked() {
                self.toggle_mode();
            }
            if ui.button("reset camera").clicked() {
                let look = &mut self.look;
                look.scene.camera = look.initial_scene.camera.clone();
                look.orbit = Orbit::from_scene(&look.initial_scene);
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

    /// Switches between MRPNN and the reference path tracer.
    pub(crate) fn toggle_mode(&mut self) {
        self.session.mode = if self.session.mode == Mode::Mrpnn {
            Mode::Reference
        } else {
            Mode::Mrpnn
        };
        self.dirty = true;
    }
}

/// The sky's controls: a constant radiance, the daylight sky (it follows the sun sliders) or
/// the opened map (open or drop an .exr/.hdr file), with intensity, rotation and turbidity.
/// Returns whether anything changed.
fn sky_controls(ui: &mut egui::Ui, sky: &mut mrpnn_scene::SkySection) -> bool {
    let mut changed = false;
    let daylight = sky.map.as_deref() == Some(mrpnn_scene::DAYLIGHT_MAP);
    let file = sky.map.clone().filter(|_| !daylight);
    ui.horizontal(|ui| {
        ui.label("sky");
        if ui.radio(sky.map.is_none(), "constant").clicked() && sky.map.is_some() {
            sky.map = None;
            changed = true;
        }
        if ui.radio(daylight, "daylight").clicked() && !daylight {
            sky.map = Some(mrpnn_scene::DAYLIGHT_MAP.into());
            sky.radiance = [0.0; 3];
            changed = true;
        }
        if let Some(f) = &file {
            let name = std::path::Path::new(f)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            ui.radio(true, format!("map {name}"))
                .on_hover_text("open or drop another .exr or .hdr to change it");
        }
    });
    if sky.map.is_none() {
        changed |= ui
            .horizontal(|ui| {
                ui.label("sky radiance");
                ui.color_edit_button_rgb(&mut sky.radiance).changed()
            })
            .inner;
    } else {
        changed |= ui
            .add(
                egui::Slider::new(&mut sky.intensity, 0.0..=4.0).text(if daylight {
                    "sky luminance"
                } else {
                    "map intensity"
                }),
            )
            .changed();
        if daylight {
            changed |= ui
                .add(egui::Slider::new(&mut sky.turbidity, 1.7..=12.0).text("turbidity"))
                .changed();
        } else {
            changed |= ui
                .add(
                    egui::Slider::new(&mut sky.rotation_degrees, -180.0..=180.0)
                        .text("map rotation (deg)"),
                )
                .changed();
        }
    }
    changed
}
