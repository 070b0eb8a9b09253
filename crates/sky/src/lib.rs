//! Environment light for the renderer: what the sky looks like from inside the cloud's world
//! and how to draw directions from it.
//!
//! - [`EnvMap`]: an equirectangular linear-RGB radiance map, read from `.exr` or `.hdr` and
//!   checked (finite, non-negative, a sane size).
//! - [`daylight`]: the Preetham et al. (1999) analytic daylight sky for a sun direction.
//! - [`Sky`]: what a scene asks for (a constant, the daylight sky or a map, scaled and rotated);
//!   [`Sky::environment`] resolves it into an [`Environment`].
//! - [`Environment`]: the resolved map with the piecewise-constant 2D distribution of pbrt's
//!   image infinite light (luminance times sin(theta)), for importance sampling. The GPU twin is
//!   `shaders/shared/lights.wgsl`.
//!
//! Convention (Mitsuba's `envmap`): +y is up; direction d looks up
//! `u = atan2(d.x, -d.z) / 2pi` (wrapped into [0, 1)) and `v = acos(d.y) / pi`, row 0 at the
//! top (straight up); `rotation_degrees` turns the map about +y (counter-clockwise seen from
//! above).

use std::f32::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest map width and height accepted, texels.
pub const MAX_MAP_SIDE: u32 = 16384;
/// Largest map accepted, texels (64 Mi: 1 GiB as the GPU's vec4 texels).
pub const MAX_MAP_TEXELS: u64 = 1 << 26;
/// Size of the map a constant sky becomes (width; the height is half): enough rows for the
/// distribution's sin(theta) weighting to sample the sphere nearly uniformly.
pub const CONSTANT_MAP_WIDTH: u32 = 64;
/// Size of the map the daylight sky is tabulated into (width; the height is half).
pub const DAYLIGHT_MAP_WIDTH: u32 = 512;

/// A map that could not be read or is not a usable radiance map.
#[derive(Debug, thiserror::Error)]
pub enum SkyError {
    /// The file could not be read or decoded.
    #[error("{path}: {message}")]
    Read {
        /// The map file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// Not `.exr` or `.hdr`.
    #[error("{0}: an environment map must be .exr or .hdr (linear RGB, equirectangular)")]
    Format(PathBuf),
    /// A size of zero or beyond the limits.
    #[error(
        "{what}: {width} x {height} texels; a map must be 1..={MAX_MAP_SIDE} per side and at most {MAX_MAP_TEXELS} texels"
    )]
    Size {
        /// The map.
        what: String,
        /// Texels across.
        width: u32,
        /// Texels down.
        height: u32,
    },
    /// A NaN, infinite or negative texel.
    #[error("{what}: texel ({x}, {y}) is {value:?}; radiance must be finite and >= 0")]
    Texel {
        /// The map.
        what: String,
        /// Column.
        x: u32,
        /// Row (0 at the top).
        y: u32,
        /// The texel.
        value: [f32; 3],
    },
    /// Parameters out of range.
    #[error("{0}")]
    Parameter(String),
}

/// An equirectangular linear-RGB radiance map (row 0 at the top, x fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    /// Texels across (u).
    pub width: u32,
    /// Texels down (v).
    pub height: u32,
    /// Radiance per texel.
    pub texels: Vec<[f32; 3]>,
}

impl EnvMap {
    /// Checks the size and every texel; `what` names the map in errors.
    pub fn new(
        what: &str,
        width: u32,
        height: u32,
        texels: Vec<[f32; 3]>,
    ) -> Result<EnvMap, SkyError> {
        let size_error = || SkyError::Size {
            what: what.into(),
            width,
            height,
        };
        if width == 0
            || height == 0
            || width > MAX_MAP_SIDE
            || height > MAX_MAP_SIDE
            || width as u64 * height as u64 > MAX_MAP_TEXELS
        {
            return Err(size_error());
        }
        if texels.len() != width as usize * height as usize {
            return Err(size_error());
        }
        if let Some(i) = texels
            .iter()
            .position(|t| t.iter().any(|c| !c.is_finite() || *c < 0.0))
        {
            return Err(SkyError::Texel {
                what: what.into(),
                x: i as u32 % width,
                y: i as u32 / width,
                value: texels[i],
            });
        }
        Ok(EnvMap {
            width,
            height,
            texels,
        })
    }

    /// A map of one radiance everywhere.
    pub fn constant(radiance: [f32; 3]) -> Result<EnvMap, SkyError> {
        let (w, h) = (CONSTANT_MAP_WIDTH, CONSTANT_MAP_WIDTH / 2);
        EnvMap::new(
            &format!("constant sky {radiance:?}"),
            w,
            h,
            vec![radiance; (w * h) as usize],
        )
    }

    /// Reads `.exr` (the first RGB(A) layer) or `.hdr` (Radiance RGBE) as linear RGB.
    pub fn load(path: &Path) -> Result<EnvMap, SkyError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let what = path.display().to_string();
        let read_error = |message: String| SkyError::Read {
            path: path.into(),
            message,
        };
        match ext.as_deref() {
            Some("exr") => {
                let image =
                    mrpnn_imaging::Image::read_exr(path).map_err(|e| read_error(e.to_string()))?;
                EnvMap::new(&what, image.width, image.height, image.pixels)
            }
            Some("hdr") => {
                let reader = image::ImageReader::open(path)
                    .map_err(|e| read_error(e.to_string()))?
                    .with_guessed_format()
                    .map_err(|e| read_error(e.to_string()))?;
                let image = reader.decode().map_err(|e| read_error(e.to_string()))?;
                let rgb = image.to_rgb32f();
                let (w, h) = rgb.dimensions();
                let texels = rgb.pixels().map(|p| p.0).collect();
                EnvMap::new(&what, w, h, texels)
            }
            _ => Err(SkyError::Format(path.into())),
        }
    }

    /// [`Self::load`], remembering the last few maps read (by path and modification time), so
    /// that a viewer that restarts its render on every slider change reads a file once.
    pub fn load_cached(path: &Path) -> Result<Arc<EnvMap>, SkyError> {
        type Cache = Vec<(PathBuf, Option<std::time::SystemTime>, Arc<EnvMap>)>;
        static CACHE: std::sync::Mutex<Cache> = std::sync::Mutex::new(Vec::new());
        let modified = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, _, map)) = cache
            .iter()
            .find(|(p, m, _)| p == path && *m == modified && modified.is_some())
        {
            return Ok(map.clone());
        }
        let map = Arc::new(EnvMap::load(path)?);
        cache.retain(|(p, _, _)| p != path);
        cache.push((path.into(), modified, map.clone()));
        if cache.len() > 4 {
            cache.remove(0);
        }
        Ok(map)
    }

    /// The texel a map-space unit direction falls in (nearest: the map is piecewise constant,
    /// as its sampling distribution).
    pub fn texel_of(&self, d: [f32; 3]) -> (u32, u32) {
        let [u, v] = direction_to_uv(d);
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = ((v * self.height as f32) as u32).min(self.height - 1);
        (x, y)
    }

    /// Radiance toward map-space unit direction `d`, interpolated bilinearly as Mitsuba's
    /// `envmap` does: column x at u = (x + 0.5) / width (wrapping around), row y at
    /// v = y / (height - 1), so row 0 is straight up and the last row straight down
    /// (`shaders/shared/lights.wgsl` `env_lookup` is the GPU twin).
    pub fn lookup(&self, d: [f32; 3]) -> [f32; 3] {
        let [u, v] = direction_to_uv(d);
        let (w, last_row) = (self.width, self.height - 1);
        let mut x = u * w as f32 - 0.5;
        x -= w as f32 * (x / w as f32).floor();
        let x0 = (x as u32).min(w - 1);
        let x1 = (x0 + 1) % w;
        let fx = x - x0 as f32;
        let y = v * last_row as f32;
        let y0 = (y as u32).min(last_row.max(1) - 1);
        let y1 = (y0 + 1).min(last_row);
        let fy = (y - y0 as f32).clamp(0.0, 1.0);
        let at = |x: u32, y: u32| self.texels[(x + w * y) as usize];
        let lerp = |a: [f32; 3], b: [f32; 3], t: f32| [0, 1, 2].map(|k| a[k] + t * (b[k] - a[k]));
        lerp(
            lerp(at(x0, y0), at(x1, y0), fx),
            lerp(at(x0, y1), at(x1, y1), fx),
            fy,
        )
    }
}

/// Equirectangular coordinates of a unit direction (see the crate docs).
pub fn direction_to_uv(d: [f32; 3]) -> [f32; 2] {
    let mut u = d[0].atan2(-d[2]) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u -= 1.0;
    }
    [u, d[1].clamp(-1.0, 1.0).acos() / PI]
}

/// The unit direction at equirectangular coordinates (u, v).
pub fn uv_to_direction(uv: [f32; 2]) -> [f32; 3] {
    let (phi, theta) = (2.0 * PI * uv[0], PI * uv[1]);
    let s = theta.sin();
    [s * phi.sin(), theta.cos(), -s * phi.cos()]
}

/// Rotates `d` about +y by `angle` radians (counter-clockwise seen from above).
pub fn rotate_y(d: [f32; 3], angle: f32) -> [f32; 3] {
    let (s, c) = angle.sin_cos();
    [c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]]
}

/// Rec. 709 luminance.
pub fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Preetham's Perez distribution: relative sky value at view zenith angle theta (as cos) and
/// angle gamma from the sun, for coefficients `k` = (A, B, C, D, E).
fn perez(k: [f32; 5], cos_theta: f32, gamma: f32) -> f32 {
    let [a, b, c, d, e] = k;
    (1.0 + a * (b / cos_theta.max(0.01)).exp())
        * (1.0 + c * (d * gamma).exp() + e * gamma.cos() * gamma.cos())
}

/// The Preetham, Shirley and Smits (1999) daylight sky for the unit direction toward the sun
/// and the atmosphere's turbidity (2 = very clear .. 10 = hazy), as a linear-sRGB map scaled so
/// that the mean luminance over the upper hemisphere (solid angle) is 1. The sun's disc is not
/// in it (the scene's sun is). The model holds for the sun above the horizon; a lower sun is
/// taken as 1 degree up. Below the horizon is a grey ground of albedo 0.3 lit by that sky.
pub fn daylight(sun: [f32; 3], turbidity: f32) -> Result<EnvMap, SkyError> {
    if !(1.7..=12.0).contains(&turbidity) {
        return Err(SkyError::Parameter(format!(
            "sky turbidity {turbidity}: the daylight model holds for 1.7..=12"
        )));
    }
    let t = turbidity;
    let n = (sun[0] * sun[0] + sun[1] * sun[1] + sun[2] * sun[2]).sqrt();
    let max_theta_s = 89f32.to_radians();
    let theta_s = (sun[1] / n).clamp(-1.0, 1.0).acos().min(max_theta_s);
    let horizontal = (sun[0] * sun[0] + sun[2] * sun[2]).sqrt();
    let (hx, hz) = if horizontal > 1e-6 {
        (sun[0] / horizontal, sun[2] / horizontal)
    } else {
        (1.0, 0.0)
    };
    let s = [theta_s.sin() * hx, theta_s.cos(), theta_s.sin() * hz];
    let ky = [
        0.1787 * t - 1.4630,
        -0.3554 * t + 0.4275,
        -0.0227 * t + 5.3251,
        0.1206 * t - 2.5771,
        -0.0670 * t + 0.3703,
    ];
    let kx = [
        -0.0193 * t - 0.2592,
        -0.0665 * t + 0.0008,
        -0.0004 * t + 0.2125,
        -0.0641 * t - 0.8989,
        -0.0033 * t + 0.0452,
    ];
    let kyc = [
        -0.0167 * t - 0.2608,
        -0.0950 * t + 0.0092,
        -0.0079 * t + 0.2102,
        -0.0441 * t - 1.6537,
        -0.0109 * t + 0.0529,
    ];
    let chi = (4.0 / 9.0 - t / 120.0) * (PI - 2.0 * theta_s);
    let zenith_y = (4.0453 * t - 4.9710) * chi.tan() - 0.2155 * t + 2.4192;
    let zenith_chroma = |m: [[f32; 4]; 3]| {
        let th = [theta_s.powi(3), theta_s.powi(2), theta_s, 1.0];
        let row = |r: [f32; 4]| r.iter().zip(th).map(|(a, b)| a * b).sum::<f32>();
        t * t * row(m[0]) + t * row(m[1]) + row(m[2])
    };
    let zenith_x = zenith_chroma([
        [0.00166, -0.00375, 0.00209, 0.0],
        [-0.02903, 0.06377, -0.03202, 0.00394],
        [0.11693, -0.21196, 0.06052, 0.25886],
    ]);
    let zenith_yc = zenith_chroma([
        [0.00275, -0.00610, 0.00317, 0.0],
        [-0.04214, 0.08970, -0.04153, 0.00516],
        [0.15346, -0.26756, 0.06670, 0.26688],
    ]);
    let sky = |d: [f32; 3]| -> [f32; 3] {
        let cos_gamma = (d[0] * s[0] + d[1] * s[1] + d[2] * s[2]).clamp(-1.0, 1.0);
        let gamma = cos_gamma.acos();
        let rel = |k| perez(k, d[1], gamma) / perez(k, 1.0, theta_s);
        let big_y = zenith_y * rel(ky);
        let x = zenith_x * rel(kx);
        let y = zenith_yc * rel(kyc);
        let (cx, cz) = (x * big_y / y, (1.0 - x - y) * big_y / y);
        [
            (3.2406 * cx - 1.5372 * big_y - 0.4986 * cz).max(0.0),
            (-0.9689 * cx + 1.8758 * big_y + 0.0415 * cz).max(0.0),
            (0.0557 * cx - 0.2040 * big_y + 1.0570 * cz).max(0.0),
        ]
    };
    let (w, h) = (DAYLIGHT_MAP_WIDTH, DAYLIGHT_MAP_WIDTH / 2);
    let mut texels = vec![[0f32; 3]; (w * h) as usize];
    // Sums over the upper rows: solid-angle mean luminance, cosine-weighted mean radiance.
    let (mut lum, mut solid) = (0f64, 0f64);
    let (mut cos_rgb, mut cos_weight) = ([0f64; 3], 0f64);
    for y in 0..h / 2 {
        for x in 0..w {
            // Where [`EnvMap::lookup`] puts the texel.
            let d = uv_to_direction([(x as f32 + 0.5) / w as f32, y as f32 / (h - 1) as f32]);
            let c = sky(d);
            let sin_theta = (1.0 - d[1] * d[1]).max(0.0).sqrt() as f64;
            lum += luminance(c) as f64 * sin_theta;
            solid += sin_theta;
            for k in 0..3 {
                cos_rgb[k] += c[k] as f64 * sin_theta * d[1] as f64;
            }
            cos_weight += sin_theta * d[1] as f64;
            texels[(x + w * y) as usize] = c;
        }
    }
    let scale = (solid / lum) as f32;
    let ground = cos_rgb.map(|c| (0.3 * c / cos_weight) as f32 * scale);
    for (i, t) in texels.iter_mut().enumerate() {
        if i < (w * h / 2) as usize {
            *t = t.map(|c| c * scale);
        } else {
            *t = ground;
        }
    }
    EnvMap::new("the daylight sky", w, h, texels)
}

/// Where a scene's sky radiance comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum SkySource {
    /// The same radiance from every direction (zero: no sky).
    Constant([f32; 3]),
    /// The Preetham daylight sky, following the sun.
    Daylight {
        /// Atmospheric turbidity, 1.7..=12.
        turbidity: f32,
    },
    /// An equirectangular map file (`.exr` or `.hdr`), read when the sky is resolved.
    File(PathBuf),
    /// An equirectangular map in memory.
    Map(Arc<EnvMap>),
}

/// The sky a render is lit by: a source, scaled and turned about +y.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    /// Where the radiance comes from.
    pub source: SkySource,
    /// Factor on the source's radiance (the daylight sky's mean luminance above the horizon).
    pub intensity: f32,
    /// Turn of the map about +y, degrees (counter-clockwise seen from above; not for the
    /// daylight sky, which follows the sun).
    pub rotation_degrees: f32,
}

impl Sky {
    /// A constant sky.
    pub fn constant(radiance: [f32; 3]) -> Sky {
        Sky {
            source: SkySource::Constant(radiance),
            intensity: 1.0,
            rotation_degrees: 0.0,
        }
    }

    /// True when no direction has any radiance (a constant zero or a zero intensity); maps are
    /// not scanned.
    pub fn is_dark(&self) -> bool {
        self.intensity == 0.0
            || matches!(self.source, SkySource::Constant(c) if c.iter().all(|v| *v == 0.0))
    }

    /// Whether the resolved environment depends on the sun's direction (the daylight sky).
    pub fn follows_sun(&self) -> bool {
        matches!(self.source, SkySource::Daylight { .. })
    }

    /// Resolves the sky for the unit direction toward the sun (reads a map file).
    pub fn environment(&self, sun: [f32; 3]) -> Result<Environment, SkyError> {
        if !self.intensity.is_finite() || self.intensity < 0.0 {
            return Err(SkyError::Parameter(format!(
                "sky intensity {}: must be finite and >= 0",
                self.intensity
            )));
        }
        if !self.rotation_degrees.is_finite() {
            return Err(SkyError::Parameter(format!(
                "sky rotation {} degrees: must be finite",
                self.rotation_degrees
            )));
        }
        let cached;
        let map: std::borrow::Cow<EnvMap> = match &self.source {
            SkySource::Constant(c) => std::borrow::Cow::Owned(EnvMap::constant(*c)?),
            SkySource::Daylight { turbidity } => {
                std::borrow::Cow::Owned(daylight(sun, *turbidity)?)
            }
            SkySource::File(path) => {
                cached = EnvMap::load_cached(path)?;
                std::borrow::Cow::Borrowed(&*cached)
            }
            SkySource::Map(m) => std::borrow::Cow::Borrowed(&**m),
        };
        // The daylight sky follows the sun and a constant needs no turn.
        let rotation = match self.source {
            SkySource::File(_) | SkySource::Map(_) => self.rotation_degrees.to_radians(),
            _ => 0.0,
        };
        let scaled = EnvMap {
            width: map.width,
            height: map.height,
            texels: map
                .texels
                .iter()
                .map(|t| t.map(|c| c * self.intensity))
                .collect(),
        };
        Ok(Environment::new(scaled, rotation))
    }
}

/// A resolved environment: the radiance map in world orientation and its sampling
/// distribution. Radiance per direction; pdfs per steradian.
#[derive(Clone, Debug)]
pub struct Environment {
    /// The map (already scaled by the sky's intensity).
    pub map: EnvMap,
    /// Turn about +y from map to world, radians.
    pub rotation: f32,
    /// Per row, the CDF over its columns (`width + 1` values from 0 to 1).
    pub conditional_cdf: Vec<f32>,
    /// The CDF over rows (`height + 1` values from 0 to 1).
    pub marginal_cdf: Vec<f32>,
    /// The integral of the sampled function (luminance times sin theta) over [0, 1]^2; 0 when
    /// the map is black (nothing to sample).
    pub integral: f32,
}

impl Environment {
    /// Builds the distribution of `map` turned by `rotation` radians about +y.
    pub fn new(map: EnvMap, rotation: f32) -> Environment {
        let (w, h) = (map.width as usize, map.height as usize);
        let mut conditional_cdf = vec![0f32; h * (w + 1)];
        let mut row_integrals = vec![0f64; h];
        for y in 0..h {
            let sin_theta = ((y as f64 + 0.5) / h as f64 * std::f64::consts::PI).sin();
            let mut acc = 0f64;
            let row = &mut conditional_cdf[y * (w + 1)..(y + 1) * (w + 1)];
            for x in 0..w {
                acc += luminance(map.texels[x + w * y]) as f64 * sin_theta;
                row[x + 1] = acc as f32;
            }
            row_integrals[y] = acc / w as f64;
            for (x, v) in row.iter_mut().enumerate() {
                *v = if acc > 0.0 {
                    (*v as f64 / acc) as f32
                } else {
                    x as f32 / w as f32
                };
            }
            row[w] = 1.0;
        }
        let total: f64 = row_integrals.iter().sum();
        let mut marginal_cdf = vec![0f32; h + 1];
        let mut acc = 0f64;
        for y in 0..h {
            acc += row_integrals[y];
            marginal_cdf[y + 1] = if total > 0.0 {
                (acc / total) as f32
            } else {
                (y + 1) as f32 / h as f32
            };
        }
        marginal_cdf[h] = 1.0;
        Environment {
            map,
            rotation,
            conditional_cdf,
            marginal_cdf,
            integral: (total / h as f64) as f32,
        }
    }

    /// Radiance arriving from world direction `d` (unit).
    pub fn radiance(&self, d: [f32; 3]) -> [f32; 3] {
        self.map.lookup(rotate_y(d, -self.rotation))
    }

    /// The sampling pdf of world direction `d` per steradian (0 for a black map).
    pub fn pdf(&self, d: [f32; 3]) -> f32 {
        if self.integral <= 0.0 {
            return 0.0;
        }
        let m = rotate_y(d, -self.rotation);
        let (x, y) = self.map.texel_of(m);
        let sin_row = ((y as f32 + 0.5) / self.map.height as f32 * PI).sin();
        let f = luminance(self.map.texels[(x + self.map.width * y) as usize]) * sin_row;
        let sin_theta = (1.0 - m[1] * m[1]).max(0.0).sqrt();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        f / self.integral / (2.0 * PI * PI * sin_theta)
    }

    /// A world direction drawn with [`Self::pdf`] from two uniform numbers in [0, 1), and its
    /// pdf; `None` for a black map.
    pub fn sample(&self, u: [f32; 2]) -> Option<([f32; 3], f32)> {
        if self.integral <= 0.0 {
            return None;
        }
        let (w, h) = (self.map.width as usize, self.map.height as usize);
        let (y, fy) = sample_cdf(&self.marginal_cdf, u[1]);
        let row = &self.conditional_cdf[y * (w + 1)..(y + 1) * (w + 1)];
        let (x, fx) = sample_cdf(row, u[0]);
        let uv = [(x as f32 + fx) / w as f32, (y as f32 + fy) / h as f32];
        let m = uv_to_direction(uv);
        let d = rotate_y(m, self.rotation);
        let pdf = self.pdf(d);
        (pdf > 0.0).then_some((d, pdf))
    }

    /// `k` directions drawn from the distribution by a (0, 2)-sequence (Hammersley) shifted by
    /// `shift` (Cranley-Patterson rotation): a stratified set, each direction with its pdf.
    pub fn stratified_directions(&self, k: u32, shift: [f32; 2]) -> Vec<([f32; 3], f32)> {
        (0..k)
            .filter_map(|i| {
                let a = ((i as f32 + 0.5) / k as f32 + shift[0]).fract();
                let b = (radical_inverse(i) + shift[1]).fract();
                self.sample([a.min(0.999_999_94), b.min(0.999_999_94)])
            })
            .collect()
    }
}

/// The base-2 radical inverse of `i` (van der Corput).
pub fn radical_inverse(i: u32) -> f32 {
    (i.reverse_bits() as f64 / 4294967296.0) as f32
}

/// Inverts a piecewise-constant CDF (n + 1 values from 0 to 1): the interval and the fraction
/// within it. Intervals of zero width are never chosen for `u` in [0, 1).
fn sample_cdf(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len() - 1;
    // The last i with cdf[i] <= u.
    let (mut lo, mut hi) = (0usize, n);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if cdf[mid] <= u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let width = cdf[lo + 1] - cdf[lo];
    let f = if width > 0.0 {
        ((u - cdf[lo]) / width).clamp(0.0, 0.999_999_94)
    } else {
        0.5
    };
    (lo, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    #[test]
    fn uv_round_trips_and_follows_the_convention() {
        // Straight up is row 0; -z is u = 0; +x is u = 1/4.
        assert!(direction_to_uv([0.0, 1.0, 0.0])[1] < 1e-6);
        assert!(direction_to_uv([0.0, 0.0, -1.0])[0].abs() < 1e-6);
        assert!((direction_to_uv([1.0, 0.0, 0.0])[0] - 0.25).abs() < 1e-6);
        for uv in [[0.1f32, 0.2], [0.7, 0.9], [0.5, 0.5]] {
            let back = direction_to_uv(uv_to_direction(uv));
            assert!((back[0] - uv[0]).abs() < 1e-5 && (back[1] - uv[1]).abs() < 1e-5);
        }
    }

    /// Lookups interpolate between texels as Mitsuba's envmap does: a horizon between two
    /// rows is a ramp, not a step; columns wrap around; a texel's own direction gives its value.
    #[test]
    fn lookups_are_bilinear_in_mitsubas_convention() {
        // 4 x 3: row 0 (up) 1.0, row 1 (horizon) 0.5, row 2 (down) 0.0; column 3 of row 1 is 2.5.
        let mut texels = vec![[1.0f32; 3]; 4];
        texels.extend([[0.5; 3], [0.5; 3], [0.5; 3], [2.5; 3]]);
        texels.extend(vec![[0.0; 3]; 4]);
        let map = EnvMap::new("m", 4, 3, texels).unwrap();
        let at = |u: f32, v: f32| map.lookup(uv_to_direction([u, v]))[0];
        // Row centres are at v = 0, 0.5, 1 (the rows' own values there).
        assert!((at(0.125, 0.5) - 0.5).abs() < 1e-5);
        assert!((at(0.375, 0.0) - 1.0).abs() < 1e-5);
        // A quarter of the way from the horizon row down: 3/4 of 0.5.
        assert!(
            (at(0.375, 0.625) - 0.375).abs() < 1e-4,
            "{}",
            at(0.375, 0.625)
        );
        // Column 3's centre is at u = 0.875; halfway to column 0 (u = 1.0 = 0.0), wrapping.
        assert!((at(0.875, 0.5) - 2.5).abs() < 1e-4);
        assert!((at(0.0, 0.5) - 1.5).abs() < 1e-4, "{}", at(0.0, 0.5));
        assert!((at(0.999_999, 0.5) - 1.5).abs() < 1e-3);
        // A one-row map is constant down the sphere.
        let one = EnvMap::new("m", 2, 1, vec![[3.0; 3], [1.0; 3]]).unwrap();
        assert!((one.lookup(uv_to_direction([0.25, 0.9]))[0] - 3.0).abs() < 1e-5);
    }

    #[test]
    fn bad_maps_are_refused_with_the_texel_named() {
        let e = EnvMap::new("m", 2, 1, vec![[0.0; 3], [f32::NAN, 0.0, 0.0]]).unwrap_err();
        assert!(e.to_string().contains("texel (1, 0)"), "{e}");
        let e = EnvMap::new("m", 1, 1, vec![[-1.0, 0.0, 0.0]]).unwrap_err();
        assert!(e.to_string().contains(">= 0"), "{e}");
        assert!(EnvMap::new("m", 0, 4, vec![]).is_err());
        assert!(EnvMap::new("m", 20000, 1, vec![[0.0; 3]; 20000]).is_err());
        let e = EnvMap::load(Path::new("sky.png")).unwrap_err();
        assert!(e.to_string().contains(".exr or .hdr"), "{e}");
        let e = EnvMap::load(Path::new("/nonexistent/sky.exr")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/sky.exr"), "{e}");
    }

    /// The pdf integrates to 1 over the sphere, and the sampler draws by it: the sample mean of
    /// f / pdf equals the integral of f, for f = the luminance of the texel a direction falls in
    /// (the piecewise-constant function the pdf is made from, where importance sampling is
    /// exact: every ratio equals the sky's total luminance power; the bilinear radiance is not).
    #[test]
    fn the_distribution_is_normalised_and_samples_its_pdf() {
        let mut texels = vec![[0.1f32, 0.2, 0.3]; 32 * 16];
        texels[5 + 32 * 3] = [50.0, 40.0, 30.0];
        texels[20 + 32 * 12] = [0.0; 3];
        let env = Environment::new(EnvMap::new("m", 32, 16, texels).unwrap(), 0.7);
        let texel_luminance = |d: [f32; 3]| {
            let (x, y) = env.map.texel_of(rotate_y(d, -env.rotation));
            luminance(env.map.texels[(x + env.map.width * y) as usize])
        };
        // Integral of pdf over the sphere, by a fine midpoint grid in (u, v).
        let n = 512;
        let mut total = 0f64;
        let mut power = 0f64;
        for j in 0..n {
            for i in 0..n {
                let uv = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                let d = uv_to_direction(uv);
                let dw = 2.0 * PI * PI * (PI * uv[1]).sin() / (n * n) as f32;
                total += (env.pdf(rotate_y(d, env.rotation)) * dw) as f64;
                power += (texel_luminance(rotate_y(d, env.rotation)) * dw) as f64;
            }
        }
        assert!((total - 1.0).abs() < 1e-3, "integral of pdf = {total}");
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        let m = 20000;
        let mut mean = 0f64;
        for _ in 0..m {
            let (d, pdf) = env.sample([next(), next()]).unwrap();
            assert!((dot(d, d) - 1.0).abs() < 1e-4);
            assert!((pdf - env.pdf(d)).abs() <= 1e-3 * pdf);
            mean += (texel_luminance(d) / pdf) as f64 / m as f64;
        }
        assert!(
            (mean / power - 1.0).abs() < 0.01,
            "E[f/pdf] = {mean}, integral {power}"
        );
    }

    #[test]
    fn daylight_is_blue_overhead_bright_near_the_sun_and_normalised() {
        let sun = [0.6f32, 0.5, 0.0];
        let map = daylight(sun, 3.0).unwrap();
        let env = Environment::new(map, 0.0);
        let zenith = env.radiance([0.0, 1.0, 0.0]);
        assert!(zenith[2] > zenith[0], "zenith {zenith:?} should be blue");
        let n = (0.61f32).sqrt();
        let near_sun = env.radiance([0.6 / n, 0.5 / n, 0.05]);
        let away = env.radiance([-0.6 / n, 0.5 / n, 0.0]);
        assert!(luminance(near_sun) > 2.0 * luminance(away));
        let ground = env.radiance([0.0, -1.0, 0.0]);
        assert!(luminance(ground) > 0.0 && luminance(ground) < luminance(zenith) * 2.0);
        assert!(daylight(sun, 0.5).is_err());
    }
}
