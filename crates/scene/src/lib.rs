//! The scene file every tool reads (TOML). World space: y up, right-handed, the volume fills
//! `[-0.5, 0.5]^3`. Unknown keys and out-of-range values are errors that name the key. Every key
//! may be left out; the values below are the defaults (a test checks that this block parses to
//! [`Scene::default_scene`]).
//!
//! ```toml
//! [volume]
//! path = "builtin:cloud"        # or a file path, relative to the scene file
//! density_scale = 128.0         # sigma_t = density_scale * rho, per unit-cube length
//! [medium]
//! albedo = [1.0, 1.0, 1.0]      # single-scattering albedo per channel, 0..1
//! g = 0.857                     # Henyey-Greenstein asymmetry, -1 < g < 1
//! [sun]
//! direction = [1.0, 0.0, 0.0]   # toward the sun; normalized on load
//! intensity = [1.0, 1.0, 1.0]   # I of algorithm.md section 1 (irradiance pi*I)
//! [sky]
//! radiance = [0.0, 0.0, 0.0]    # constant environment radiance; 0 = sun only
//! # map = "sky.exr"             # or .hdr: an equirectangular linear-RGB map (radiance then 0),
//! #                             # or "builtin:daylight": the Preetham sky, following the sun
//! intensity = 1.0               # factor on the map (the daylight sky's mean luminance)
//! rotation_degrees = 0.0        # turn of the map about +y
//! turbidity = 3.0               # of the daylight sky: 1.7 (clear) .. 12 (hazy)
//! [camera]
//! position = [0.0, 0.0, 1.6]
//! look_at = [0.0, 0.0, 0.0]
//! up = [0.0, 1.0, 0.0]
//! fov_y_degrees = 45.0
//! width = 256
//! height = 256
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A scene file that could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The scene file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type (the message names the key).
    #[error("{path}: {message}")]
    Parse {
        /// The scene file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A value outside its range.
    #[error("{}`{key}` = {value}: {requirement}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Range {
        /// The scene file, if any.
        path: Option<PathBuf>,
        /// The key, e.g. `medium.g`.
        key: &'static str,
        /// The offending value, as written.
        value: String,
        /// What the value must satisfy.
        requirement: &'static str,
    },
}

/// `[volume]`: which density grid, and how dense.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeSection {
    /// `builtin:cloud` or a file path (relative paths are relative to the scene file).
    pub path: String,
    /// Extinction per unit density per unit-cube length (`sigma_t = density_scale * rho`).
    pub density_scale: f32,
}

/// `[medium]`: homogeneous scattering properties.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MediumSection {
    /// Single-scattering albedo per channel (RGB), each in [0, 1].
    pub albedo: [f32; 3],
    /// Henyey-Greenstein asymmetry, -1 < g < 1.
    pub g: f32,
}

/// `[sun]`: a distant light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SunSection {
    /// Direction toward the sun (normalized on load).
    pub direction: [f32; 3],
    /// Sun colour times intensity, `I` of algorithm.md section 1 (irradiance `pi * I`), each >= 0.
    pub intensity: [f32; 3],
}

/// `[sky]`: environment light, a constant radiance or a map (`mrpnn_sky` documents the
/// equirectangular convention).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkySection {
    /// Constant radiance from every direction (RGB), each >= 0; zero with a map.
    pub radiance: [f32; 3],
    /// An `.exr`/`.hdr` equirectangular map (relative to the scene file), or
    /// `builtin:daylight` for the analytic daylight sky that follows the sun.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// Factor on the map's radiance, >= 0 (the daylight sky's mean luminance above the horizon).
    pub intensity: f32,
    /// Turn of the map about +y, degrees.
    pub rotation_degrees: f32,
    /// Turbidity of the daylight sky, 1.7..=12.
    pub turbidity: f32,
}

/// `sky.map` for the built-in daylight sky.
pub const DAYLIGHT_MAP: &str = "builtin:daylight";

/// `[camera]`: a pinhole camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSection {
    /// Eye position, world units.
    pub position: [f32; 3],
    /// Point looked at, world units.
    pub look_at: [f32; 3],
    /// Up hint.
    pub up: [f32; 3],
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_degrees: f32,
    /// Image width, pixels (1..=16384).
    pub width: u32,
    /// Image height, pixels (1..=16384).
    pub height: u32,
}

/// A whole scene.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// The density grid.
    pub volume: VolumeSection,
    /// Scattering properties.
    pub medium: MediumSection,
    /// The sun.
    pub sun: SunSection,
    /// The sky.
    pub sky: SkySection,
    /// The camera.
    pub camera: CameraSection,
}

impl Default for VolumeSection {
    fn default() -> Self {
        VolumeSection {
            path: "builtin:cloud".into(),
            density_scale: 128.0,
        }
    }
}
impl Default for MediumSection {
    fn default() -> Self {
        MediumSection {
            albedo: [1.0; 3],
            g: 0.857,
        }
    }
}
impl Default for SunSection {
    fn default() -> Self {
        SunSection {
            direction: [1.0, 0.0, 0.0],
            intensity: [1.0; 3],
        }
    }
}
impl Default for SkySection {
    fn default() -> Self {
        SkySection {
            radiance: [0.0; 3],
            map: None,
            intensity: 1.0,
            rotation_degrees: 0.0,
            turbidity: 3.0,
        }
    }
}
impl Default for CameraSection {
    fn default() -> Self {
        CameraSection {
            position: [0.0, 0.0, 1.6],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_degrees: 45.0,
            width: 256,
            height: 256,
        }
    }
}

/// Largest image side accepted, pixels.
pub const MAX_IMAGE_SIDE: u32 = 16384;

fn norm(v: [f32; 3]) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl Scene {
    /// The embedded default scene: the built-in cloud lit from the side (sun only).
    pub fn default_scene() -> Scene {
        Scene::default()
    }

    /// Parses TOML text; `path` (if any) names the file in errors and anchors relative paths.
    pub fn from_toml(text: &str, path: Option<&Path>) -> Result<Scene, SceneError> {
        let shown = path
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("<scene>"));
        let mut scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            path: shown,
            message: e.to_string().trim_end().to_string(),
        })?;
        if let Some(dir) = path.and_then(Path::parent)
            && !scene.volume.path.starts_with("builtin:")
            && Path::new(&scene.volume.path).is_relative()
        {
            scene.volume.path = dir.join(&scene.volume.path).to_string_lossy().into_owned();
        }
        if let (Some(dir), Some(map)) = (path.and_then(Path::parent), &scene.sky.map)
            && !map.starts_with("builtin:")
            && Path::new(map).is_relative()
        {
            scene.sky.map = Some(dir.join(map).to_string_lossy().into_owned());
        }
        scene.validate().map_err(|e| match e {
            SceneError::Range {
                key,
                value,
                requirement,
                ..
            } => SceneError::Range {
                path: path.map(Path::to_path_buf),
                key,
                value,
                requirement,
            },
            e => e,
        })?;
        scene.sun.direction = scene.sun.direction.map(|c| c / norm(scene.sun.direction));
        Ok(scene)
    }

    /// The scene a path names: a scene file (`.toml`), or any other file as a volume placed in
    /// the default scene (its camera, light and medium), as the viewer opens it. The volume is
    /// not read here.
    pub fn load_or_volume(path: &Path) -> Result<Scene, SceneError> {
        let ext = path.extension().and_then(|e| e.to_str());
        if ext.is_some_and(|e| e.eq_ignore_ascii_case("toml")) {
            Scene::load(path)
        } else {
            let mut scene = Scene::default_scene();
            scene.volume.path = path.to_string_lossy().into_owned();
            Ok(scene)
        }
    }

    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            path: path.into(),
            source: e,
        })?;
        Scene::from_toml(&text, Some(path))
    }

    /// The scene as TOML (what [`Scene::from_toml`] reads back to the same scene).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene serialises")
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self) -> Result<(), SceneError> {
        let range = |key, value: String, requirement| SceneError::Range {
            path: None,
            key,
            value,
            requirement,
        };
        let finite3 = |v: [f32; 3]| v.iter().all(|c| c.is_finite());
        let d = self.volume.density_scale;
        if !(d.is_finite() && d >= 0.0) {
            return Err(range(
                "volume.density_scale",
                d.to_string(),
                "must be finite and >= 0",
            ));
        }
        let a = self.medium.albedo;
        if !a.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(range(
                "medium.albedo",
                format!("{a:?}"),
                "each channel must lie in [0, 1]",
            ));
        }
        let g = self.medium.g;
        if !(g > -1.0 && g < 1.0) {
            return Err(range(
                "medium.g",
                g.to_string(),
                "must lie strictly between -1 and 1",
            ));
        }
        let s = self.sun.direction;
        if !finite3(s) || norm(s) < 1e-12 || !norm(s).is_finite() {
            return Err(range(
                "sun.direction",
                format!("{s:?}"),
                "must be finite and non-zero",
            ));
        }
        let i = self.sun.intensity;
        if !i.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return Err(range(
                "sun.intensity",
                format!("{i:?}"),
                "each channel must be finite and >= 0",
            ));
        }
        let r = self.sky.radiance;
        if !r.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return Err(range(
                "sky.radiance",
                format!("{r:?}"),
                "each channel must be finite and >= 0",
            ));
        }
        let sky = &self.sky;
        if let Some(map) = &sky.map {
            if r.iter().any(|c| *c != 0.0) {
                return Err(range(
                    "sky.radiance",
                    format!("{r:?}"),
                    "must be absent or zero when sky.map is given",
                ));
            }
            if map.starts_with("builtin:") && map != DAYLIGHT_MAP {
                return Err(range(
                    "sky.map",
                    map.clone(),
                    "the only built-in map is builtin:daylight",
                ));
            }
        }
        if !(sky.intensity.is_finite() && sky.intensity >= 0.0) {
            return Err(range(
                "sky.intensity",
                sky.intensity.to_string(),
                "must be finite and >= 0",
            ));
        }
        if !sky.rotation_degrees.is_finite() {
            return Err(range(
                "sky.rotation_degrees",
                sky.rotation_degrees.to_string(),
                "must be finite",
            ));
        }
        if !(1.7..=12.0).contains(&sky.turbidity) {
            return Err(range(
                "sky.turbidity",
                sky.turbidity.to_string(),
                "must lie in 1.7..=12",
            ));
        }
        let c = &self.camera;
        for (key, v) in [
            ("camera.position", c.position),
            ("camera.look_at", c.look_at),
            ("camera.up", c.up),
        ] {
            if !finite3(v) {
                return Err(range(key, format!("{v:?}"), "must be finite"));
            }
        }
        let forward = [0, 1, 2].map(|k| c.look_at[k] - c.position[k]);
        if norm(forward) < 1e-9 {
            return Err(range(
                "camera.look_at",
                format!("{:?}", c.look_at),
                "must differ from camera.position",
            ));
        }
        let cross = [
            forward[1] * c.up[2] - forward[2] * c.up[1],
            forward[2] * c.up[0] - forward[0] * c.up[2],
            forward[0] * c.up[1] - forward[1] * c.up[0],
        ];
        if norm(cross) < 1e-9 * norm(forward) * norm(c.up).max(1e-30) || norm(c.up) < 1e-12 {
            return Err(range(
                "camera.up",
                format!("{:?}", c.up),
                "must be non-zero and not parallel to the view direction",
            ));
        }
        if !(c.fov_y_degrees > 0.0 && c.fov_y_degrees < 180.0) {
            return Err(range(
                "camera.fov_y_degrees",
                c.fov_y_degrees.to_string(),
                "must lie strictly between 0 and 180",
            ));
        }
        for (key, v) in [("camera.width", c.width), ("camera.height", c.height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(range(key, v.to_string(), "must lie in 1..=16384"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_is_a_scene_file_or_a_volume_in_the_default_scene() {
        let v = Scene::load_or_volume(Path::new("clouds/storm.VDB")).unwrap();
        assert_eq!(v.volume.path, "clouds/storm.VDB");
        assert_eq!(
            Scene {
                volume: Scene::default_scene().volume,
                ..v
            },
            Scene::default_scene()
        );
        let e = Scene::load_or_volume(Path::new("no/such/scene.TOML")).unwrap_err();
        assert!(e.to_string().contains("scene.TOML"), "{e}");
    }

    #[test]
    fn the_documented_example_is_the_default_scene() {
        let doc: String = include_str!("lib.rs")
            .lines()
            .filter_map(|l| l.strip_prefix("//!"))
            .skip_while(|l| l.trim() != "```toml")
            .skip(1)
            .take_while(|l| l.trim() != "```")
            .map(|l| format!("{}\n", l.trim_start()))
            .collect();
        assert!(doc.contains("[camera]"), "{doc}");
        assert_eq!(
            Scene::from_toml(&doc, None).unwrap(),
            Scene::default_scene()
        );
    }

    #[test]
    fn defaults_round_trip_through_toml() {
        let s = Scene::default_scene();
        assert_eq!(Scene::from_toml(&s.to_toml(), None).unwrap(), s);
    }

    #[test]
    fn partial_files_take_defaults_and_normalise_the_sun() {
        let s = Scene::from_toml(
            "[sun]\ndirection = [0.0, 2.0, 0.0]\n[medium]\ng = 0.3\n",
            None,
        )
        .unwrap();
        assert_eq!(s.sun.direction, [0.0, 1.0, 0.0]);
        assert_eq!(s.medium.g, 0.3);
        assert_eq!(s.camera, CameraSection::default());
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        let e = Scene::from_toml("[medium]\nalbdo = [1.0, 1.0, 1.0]\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("albdo"), "{e}");
        let e = Scene::from_toml("[lights]\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lights"), "{e}");
        for (text, key) in [
            ("[medium]\ng = 1.0", "medium.g"),
            ("[medium]\nalbedo = [1.0, 1.5, 0.0]", "medium.albedo"),
            ("[volume]\ndensity_scale = -2.0", "volume.density_scale"),
            ("[sun]\ndirection = [0.0, 0.0, 0.0]", "sun.direction"),
            ("[sun]\nintensity = [1.0, -1.0, 0.0]", "sun.intensity"),
            ("[sky]\nradiance = [nan, 0.0, 0.0]", "sky.radiance"),
            (
                "[sky]\nradiance = [1.0, 0.0, 0.0]\nmap = \"a.exr\"",
                "sky.radiance",
            ),
            ("[sky]\nmap = \"builtin:night\"", "sky.map"),
            ("[sky]\nintensity = -1.0", "sky.intensity"),
            ("[sky]\nturbidity = 0.5", "sky.turbidity"),
            ("[camera]\nwidth = 0", "camera.width"),
            ("[camera]\nfov_y_degrees = 180.0", "camera.fov_y_degrees"),
            ("[camera]\nup = [0.0, 0.0, 1.0]", "camera.up"),
            ("[camera]\nlook_at = [0.0, 0.0, 1.6]", "camera.look_at"),
        ] {
            let e = Scene::from_toml(text, Some(Path::new("s.toml")))
                .unwrap_err()
                .to_string();
            assert!(e.contains(key) && e.contains("s.toml"), "{text}: {e}");
        }
        let e = Scene::from_toml("[camera]\nwidth = \"wide\"", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("width"), "{e}");
    }

    #[test]
    fn mangled_scene_files_never_panic() {
        let text = Scene::default_scene().to_toml();
        let bytes = text.as_bytes();
        let mut state = 5u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize
        };
        for cut in 0..bytes.len() {
            if let Ok(t) = std::str::from_utf8(&bytes[..cut]) {
                let _ = Scene::from_toml(t, None);
            }
        }
        for _ in 0..3000 {
            let mut b = bytes.to_vec();
            let i = next() % b.len();
            b[i] ^= 1 << (next() % 7);
            if let Ok(t) = std::str::from_utf8(&b)
                && let Ok(s) = Scene::from_toml(t, None)
            {
                s.validate().expect("whatever parses is valid");
            }
        }
    }

    #[test]
    fn relative_volume_paths_follow_the_scene_file() {
        let s = Scene::from_toml(
            "[volume]\npath = \"clouds/a.vdb\"",
            Some(Path::new("/data/scenes/s.toml")),
        )
        .unwrap();
        assert_eq!(s.volume.path, "/data/scenes/clouds/a.vdb");
    }
}
