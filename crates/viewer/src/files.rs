//! Files in and out: the scene or volume to open (command line, drop, the in-app browser) and
//! the image and scene to save, never overwriting what is there.

use crate::app::App;
use crate::controls::Look;
use eframe::egui;
use mrpnn_scene::Scene;
use std::path::{Path, PathBuf};

/// The scene a command-line or dropped path stands for: a scene file, or a volume (or a
/// folder of numbered volume files, played as a sequence) in the default scene.
pub fn load_input(input: Option<&Path>) -> Result<Scene, String> {
    let mut scene = match input {
        Some(p) => Scene::load_or_volume(p).map_err(|e| e.to_string())?,
        None => Scene::default_scene(),
    };
    scene.volume.path = mrpnn_volume::sequence::volume_path(&scene.volume.path)?;
    Ok(scene)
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

/// A file dropped on a page and read by the browser (asynchronously): its name and bytes.
pub(crate) type Arriving =
    std::sync::Arc<std::sync::Mutex<Option<(String, Result<Vec<u8>, String>)>>>;

impl App {
    /// A file dropped on the window: opened by its path natively; in a page, which gives names
    /// and not paths, read by the browser first and opened from its bytes when they arrive.
    pub(crate) fn receive(&mut self, file: eframe::egui::DroppedFileHandle) {
        #[cfg(target_arch = "wasm32")]
        {
            let slot = self.arriving.clone();
            self.status = format!("reading {}...", file.path().display());
            wasm_bindgen_futures::spawn_local(async move {
                let name = file.path().to_string_lossy().into_owned();
                let bytes = file.bytes_async().await;
                *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some((name, bytes));
            });
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let path = file.path().to_path_buf();
            self.status = match self.open(&path) {
                Ok(()) => format!("opened {}", path.display()),
                Err(e) => format!("could not open {}: {e}", path.display()),
            };
        }
    }

    /// Whether a dropped file is being read (its reading holds the other handle on the slot).
    pub(crate) fn receiving(&self) -> bool {
        std::sync::Arc::strong_count(&self.arriving) > 1
    }

    /// Opens a dropped or chosen scene or volume file; a bad file leaves the current scene as
    /// it was.
    pub(crate) fn open(&mut self, path: &Path) -> Result<(), String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if matches!(ext.as_deref(), Some("exr" | "hdr")) {
            // An environment map: it lights the current scene (read and checked now, so that a
            // bad map leaves the sky as it was).
            mrpnn_sky::EnvMap::load_cached(path).map_err(|e| e.to_string())?;
            let sky = &mut self.look.scene.sky;
            sky.map = Some(path.to_string_lossy().into_owned());
            sky.radiance = [0.0; 3];
            self.dirty = true;
            return Ok(());
        }
        let mut scene = load_input(Some(path))?;
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            // A volume alone keeps the current lighting, medium and camera.
            let volume = scene.volume.path.clone();
            scene = self.look.current_scene();
            scene.volume.path = volume;
        }
        let (playback, grid) = crate::playback::Playback::open(&scene.volume.path)?;
        self.show_volume(scene, playback, &grid)
    }

    /// Opens a volume file given as its bytes (dropped on a page, which has no file system)
    /// in the current scene; a bad file leaves the scene as it was.
    pub(crate) fn open_bytes(&mut self, name: &str, bytes: &[u8]) -> Result<(), String> {
        let grid =
            mrpnn_volume::volume_from_bytes(Path::new(name), bytes).map_err(|e| e.to_string())?;
        let mut scene = self.look.current_scene();
        scene.volume.path = name.to_string();
        self.show_volume(scene, None, &grid)
    }

    fn show_volume(
        &mut self,
        mut scene: Scene,
        playback: Option<crate::playback::Playback>,
        grid: &mrpnn_volume::Volume,
    ) -> Result<(), String> {
        self.session
            .renderer
            .set_volume(&self.session.ctx, grid)
            .map_err(|e| e.to_string())?;
        (scene.camera.width, scene.camera.height) = self.session.size();
        self.playback = playback;
        self.look = Look::new(scene);
        self.dirty = true;
        Ok(())
    }

    /// A small file browser (folders and openable files of one folder) in a window.
    pub(crate) fn file_browser(&mut self, ctx: &egui::Context) {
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
                                "toml" | "vdb" | "vol" | "bin" | "raw" | "json" | "exr" | "hdr"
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

    fn write_image(&self, stem: &str) -> Result<(), String> {
        let image = self.session.image()?;
        image
            .write_exr(Path::new(&format!("{stem}.exr")))
            .map_err(|e| e.to_string())?;
        image
            .write_png(
                Path::new(&format!("{stem}.png")),
                self.display.tone_map,
                self.display.exposure,
            )
            .map_err(|e| e.to_string())
    }

    /// The current settings as a scene that `mrpnn render` reproduces.
    fn write_scene(&self, stem: &str) -> Result<(), String> {
        self.look.settings()?;
        let scene = self.look.current_scene();
        std::fs::write(format!("{stem}.toml"), scene.to_toml()).map_err(|e| e.to_string())
    }

    /// Saves STEM.exr, STEM.png and STEM.toml, refusing if any of them exists.
    pub(crate) fn save_to(&self, stem: &str) -> Result<(), String> {
        for ext in ["exr", "png", "toml"] {
            if Path::new(&format!("{stem}.{ext}")).exists() {
                return Err(format!("{stem}.{ext} exists; not overwriting it"));
            }
        }
        self.write_image(stem)?;
        self.write_scene(stem)
    }

    pub(crate) fn save_image(&self) -> Result<String, String> {
        let stem = free_stem("mrpnn-view", &["exr", "png"]);
        self.write_image(&stem)?;
        Ok(format!("saved {stem}.exr and {stem}.png"))
    }

    pub(crate) fn save_scene(&self) -> Result<String, String> {
        let stem = free_stem("mrpnn-view", &["toml"]);
        self.write_scene(&stem)?;
        Ok(format!("saved {stem}.toml"))
    }
}
