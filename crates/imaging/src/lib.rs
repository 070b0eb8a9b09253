//! Linear RGB radiance images: EXR for data, tone-mapped PNG for people, and the error metrics
//! the project reports (RMSE, relative RMSE, the paper's tone-mapped luminance RMSE, PSNR).

use std::path::{Path, PathBuf};

/// Image I/O failures.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// Reading or writing failed.
    #[error("{path}: {message}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Two images that must match in size do not.
    #[error("image sizes differ: {0} x {1} vs {2} x {3}")]
    SizeMismatch(u32, u32, u32, u32),
}

/// A linear RGB image, row-major from the top-left pixel, radiance in the scene's units.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// One RGB triple per pixel, row-major.
    pub pixels: Vec<[f32; 3]>,
}

/// How linear radiance becomes display values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToneMap {
    /// Stephen Hill's fitted ACES (RRT + ODT), then sRGB encoding.
    #[default]
    AcesFitted,
    /// Clamp to [0, 1], then sRGB encoding.
    Clamp,
}

impl std::str::FromStr for ToneMap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "aces" => Ok(ToneMap::AcesFitted),
            "clamp" => Ok(ToneMap::Clamp),
            other => Err(format!("unknown tone map {other:?}: use aces or clamp")),
        }
    }
}

fn srgb_encode(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

fn mat3(m: [[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn aces_fitted(c: [f32; 3]) -> [f32; 3] {
    const INPUT: [[f32; 3]; 3] = [
        [0.59719, 0.35458, 0.04823],
        [0.07600, 0.90834, 0.01566],
        [0.02840, 0.13383, 0.83777],
    ];
    const OUTPUT: [[f32; 3]; 3] = [
        [1.60475, -0.53108, -0.07367],
        [-0.10208, 1.10813, -0.00605],
        [-0.00327, -0.07276, 1.07602],
    ];
    let v = mat3(INPUT, c);
    let v = v.map(|x| {
        (x * (x + 0.024_578_6) - 0.000_090_537) / (x * (0.983_729 * x + 0.432_951) + 0.238_081)
    });
    mat3(OUTPUT, v).map(|x| x.clamp(0.0, 1.0))
}

/// The paper's Table 1 tone map: `(x / (1 + x))^(1/2.2)` per channel.
pub fn paper_tonemap(x: f32) -> f32 {
    let x = x.max(0.0);
    (x / (1.0 + x)).powf(1.0 / 2.2)
}

/// Rec. 709 luminance.
pub fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![[0.0; 3]; (width * height) as usize],
        }
    }

    /// Pixel (x, y), y = 0 at the top.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[(x + self.width * y) as usize]
    }

    /// Mean of each channel.
    pub fn mean(&self) -> [f64; 3] {
        let mut m = [0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                m[c] += p[c] as f64;
            }
        }
        m.map(|v| v / self.pixels.len() as f64)
    }

    /// Whether any channel of any pixel is NaN or infinite.
    pub fn has_non_finite(&self) -> bool {
        self.pixels.iter().flatten().any(|v| !v.is_finite())
    }

    /// Display-referred 8-bit sRGB: radiance times `2^exposure`, then the tone map.
    pub fn to_srgb8(&self, tone_map: ToneMap, exposure: f32) -> Vec<u8> {
        let scale = exposure.exp2();
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            let c = p.map(|v| if v.is_finite() { v * scale } else { 0.0 });
            let mapped = match tone_map {
                ToneMap::AcesFitted => aces_fitted(c),
                ToneMap::Clamp => c,
            };
            out.extend(mapped.map(|v| (srgb_encode(v) * 255.0 + 0.5) as u8));
        }
        out
    }

    /// Writes a tone-mapped PNG.
    pub fn write_png(
        &self,
        path: &Path,
        tone_map: ToneMap,
        exposure: f32,
    ) -> Result<(), ImageError> {
        let img =
            image::RgbImage::from_raw(self.width, self.height, self.to_srgb8(tone_map, exposure))
                .expect("buffer matches the size");
        img.save(path).map_err(|e| ImageError::Io {
            path: path.into(),
            message: e.to_string(),
        })
    }

    /// Writes linear f32 RGB OpenEXR.
    pub fn write_exr(&self, path: &Path) -> Result<(), ImageError> {
        exr::prelude::write_rgb_file(path, self.width as usize, self.height as usize, |x, y| {
            let p = self.pixels[x + self.width as usize * y];
            (p[0], p[1], p[2])
        })
        .map_err(|e| ImageError::Io {
            path: path.into(),
            message: e.to_string(),
        })
    }

    /// Reads the first RGB(A) layer of an OpenEXR file as linear f32.
    pub fn read_exr(path: &Path) -> Result<Image, ImageError> {
        let image = exr::prelude::read_first_rgba_layer_from_file(
            path,
            |res, _| crate::Image::new(res.width() as u32, res.height() as u32),
            |img: &mut crate::Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let w = img.width as usize;
                img.pixels[pos.x() + w * pos.y()] = [r, g, b];
            },
        )
        .map_err(|e| ImageError::Io {
            path: path.into(),
            message: e.to_string(),
        })?;
        Ok(image.layer_data.channel_data.pixels)
    }
}

/// Differences between an image and a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// RMSE of linear radiance over all pixels and channels.
    pub rmse: f64,
    /// `rmse` divided by the reference's root-mean-square radiance.
    pub relative_rmse: f64,
    /// The paper's Table 1 measure: RMSE of the luminance of `(x/(1+x))^(1/2.2)`, times 100.
    pub tonemapped_rmse_x100: f64,
    /// PSNR (dB) of the same tone-mapped RGB values (peak 1).
    pub psnr_db: f64,
    /// Ratio of the image's mean luminance to the reference's (1 = same brightness).
    pub mean_ratio: f64,
    /// Pixels whose three channels equal the reference's bit for bit.
    pub identical_pixels: usize,
}

/// Compares `image` against `reference`.
pub fn compare(image: &Image, reference: &Image) -> Result<Metrics, ImageError> {
    if image.width != reference.width || image.height != reference.height {
        return Err(ImageError::SizeMismatch(
            image.width,
            image.height,
            reference.width,
            reference.height,
        ));
    }
    let n = image.pixels.len() as f64;
    let (mut se, mut ref2, mut tm_lum, mut tm_rgb, mut lum_a, mut lum_b) =
        (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    let mut identical_pixels = 0;
    for (a, b) in image.pixels.iter().zip(&reference.pixels) {
        identical_pixels += (a.map(f32::to_bits) == b.map(f32::to_bits)) as usize;
        for c in 0..3 {
            se += ((a[c] - b[c]) as f64).powi(2);
            ref2 += (b[c] as f64).powi(2);
            tm_rgb += ((paper_tonemap(a[c]) - paper_tonemap(b[c])) as f64).powi(2);
        }
        let (ta, tb) = (a.map(paper_tonemap), b.map(paper_tonemap));
        tm_lum += ((luminance(ta) - luminance(tb)) as f64).powi(2);
        lum_a += luminance(*a) as f64;
        lum_b += luminance(*b) as f64;
    }
    let rmse = (se / (3.0 * n)).sqrt();
    let mse_tm = tm_rgb / (3.0 * n);
    Ok(Metrics {
        rmse,
        relative_rmse: rmse / (ref2 / (3.0 * n)).sqrt().max(1e-30),
        tonemapped_rmse_x100: 100.0 * (tm_lum / n).sqrt(),
        psnr_db: if mse_tm > 0.0 {
            10.0 * (1.0 / mse_tm).log10()
        } else {
            f64::INFINITY
        },
        mean_ratio: lum_a / lum_b.max(1e-30),
        identical_pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trips_exactly_and_png_writes() {
        let mut img = Image::new(5, 3);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            *p = [i as f32 * 0.37, 1e-6 * i as f32, 1e4 + i as f32];
        }
        let dir = std::env::temp_dir().join(format!("mrpnn-imaging-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        img.write_exr(&dir.join("a.exr")).unwrap();
        assert_eq!(Image::read_exr(&dir.join("a.exr")).unwrap(), img);
        img.write_png(&dir.join("a.png"), ToneMap::AcesFitted, 0.0)
            .unwrap();
        assert!(Image::read_exr(&dir.join("missing.exr")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn metrics_of_known_differences() {
        let mut a = Image::new(2, 2);
        let mut b = Image::new(2, 2);
        for p in &mut b.pixels {
            *p = [1.0; 3];
        }
        for p in &mut a.pixels {
            *p = [1.5; 3];
        }
        let m = compare(&a, &b).unwrap();
        assert!((m.rmse - 0.5).abs() < 1e-12 && (m.relative_rmse - 0.5).abs() < 1e-12);
        assert!((m.mean_ratio - 1.5).abs() < 1e-6);
        let want = 100.0 * (paper_tonemap(1.5) - paper_tonemap(1.0)) as f64;
        assert!((m.tonemapped_rmse_x100 - want).abs() < 1e-4, "{m:?}");
        assert_eq!(compare(&b, &b).unwrap().psnr_db, f64::INFINITY);
        assert!(compare(&a, &Image::new(1, 1)).is_err());
    }

    #[test]
    fn tone_maps_are_monotone_and_bounded() {
        let mut prev = [0u8; 2];
        for i in 0..200 {
            let img = Image {
                width: 1,
                height: 1,
                pixels: vec![[i as f32 * 0.05; 3]],
            };
            let v = [ToneMap::AcesFitted, ToneMap::Clamp].map(|t| img.to_srgb8(t, 0.0)[0]);
            assert!(v[0] >= prev[0] && v[1] >= prev[1]);
            prev = v;
        }
        assert_eq!(prev[1], 255);
    }
}
