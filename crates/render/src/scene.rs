//! [`GpuScene`]: one volume on the GPU with the precomputed features of algorithm.md section 2
//! (density mips, transmittance fields, phase LUT), each a cache keyed by its inputs. Every
//! kernel (the MRPNN renderer, the path tracer, the descriptor pass, the label walks) takes a
//! `GpuScene`; every command and the viewer compose one.

use crate::passes::density_mips::DensityMips;
use crate::passes::descriptor::{DESCRIPTOR_GROUP, stencil_points};
use crate::passes::phase_lut::PhaseLut;
use crate::passes::transmittance_fields::TransmittanceFields;
use crate::volume::grid_key;
use crate::{GpuContext, Majorant, RenderError, RenderSettings, VolumeGpu, readback, sizes};
use mrpnn_volume::DenseGrid;
use std::time::{Duration, Instant};

/// The scene parameters the features depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureInputs {
    /// Direction toward the light (must be finite and non-zero; the fields use it normalised).
    pub light: [f32; 3],
    /// Extinction per unit density and unit-cube length (`eps`); finite, >= 0.
    pub density_scale: f32,
    /// Henyey-Greenstein asymmetry, -1 < g < 1.
    pub g: f32,
}

impl FeatureInputs {
    /// The inputs of a render's settings.
    pub fn of(settings: &RenderSettings) -> FeatureInputs {
        FeatureInputs {
            light: settings.sun_direction,
            density_scale: settings.density_scale,
            g: settings.g,
        }
    }

    /// Checks the ranges and returns the unit light direction.
    pub fn validate(&self) -> Result<[f32; 3], RenderError> {
        let [x, y, z] = self.light;
        let len = (x * x + y * y + z * z).sqrt();
        if !len.is_finite() || len < 1e-20 {
            return Err(RenderError::InvalidParameter(format!(
                "light direction {:?} must be finite and non-zero",
                self.light
            )));
        }
        if !self.density_scale.is_finite() || self.density_scale < 0.0 {
            return Err(RenderError::InvalidParameter(format!(
                "density_scale {} must be finite and >= 0",
                self.density_scale
            )));
        }
        if !(self.g > -1.0 && self.g < 1.0) {
            return Err(RenderError::InvalidParameter(format!(
                "g {} must lie strictly between -1 and 1",
                self.g
            )));
        }
        Ok([x / len, y / len, z / len])
    }
}

/// How many times each feature has been built since the scene was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RebuildCounts {
    /// Density mip chain builds.
    pub density_mips: u32,
    /// Transmittance field builds.
    pub transmittance_fields: u32,
    /// Phase LUT builds.
    pub phase_lut: u32,
}

/// Which features one update rebuilt.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rebuilt {
    /// The density mips.
    pub density_mips: bool,
    /// The transmittance fields.
    pub transmittance_fields: bool,
    /// The phase LUT.
    pub phase_lut: bool,
}

impl Rebuilt {
    /// One line for a status bar, e.g. `rebuilt phase LUT` or `nothing rebuilt`.
    pub fn describe(&self) -> String {
        let names: Vec<&str> = [
            ("density mips", self.density_mips),
            ("transmittance fields", self.transmittance_fields),
            ("phase LUT", self.phase_lut),
        ]
        .iter()
        .filter(|(_, r)| *r)
        .map(|(n, _)| *n)
        .collect();
        if names.is_empty() {
            "nothing rebuilt".into()
        } else {
            format!("rebuilt {}", names.join(", "))
        }
    }
}

/// Wall time of each pass one timed update ran (`None`: not rebuilt).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// The density mips pass.
    pub density_mips: Option<Duration>,
    /// The transmittance fields pass.
    pub transmittance_fields: Option<Duration>,
    /// The phase LUT pass.
    pub phase_lut: Option<Duration>,
}

#[derive(Clone, Copy, PartialEq)]
struct TransmittanceKey {
    light: [u32; 3],
    density_scale: u32,
}

/// The feature textures, the passes that fill them and the descriptor bind group over them;
/// made on the first update (a scene only the path tracer uses never allocates them).
struct Features {
    mips_pass: DensityMips,
    transmittance_pass: TransmittanceFields,
    lut_pass: PhaseLut,
    mips: wgpu::Texture,
    transmittance: wgpu::Texture,
    phase_lut: wgpu::Texture,
    descriptor_group: wgpu::BindGroup,
    /// Key of the volume the mips were built from.
    mips_key: Option<u64>,
    transmittance_key: Option<TransmittanceKey>,
    lut_key: Option<u32>,
}

fn feature_texture(
    ctx: &GpuContext,
    label: &str,
    dimension: wgpu::TextureDimension,
    size: [u32; 3],
    levels: u32,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: size[2],
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// The samplers of the filtered descriptor lookups: linear within a level, the nearest level,
/// zero outside (clamped to the edge where the adapter has no border addressing: the filtered
/// gather then refuses to compile) and clamped to the edge.
fn descriptor_samplers(ctx: &GpuContext) -> (wgpu::Sampler, wgpu::Sampler) {
    let sampler = |label, address_mode, border_color| {
        ctx.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some(label),
            address_mode_u: address_mode,
            address_mode_v: address_mode,
            address_mode_w: address_mode,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            border_color,
            ..Default::default()
        })
    };
    let border = ctx
        .device
        .features()
        .contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER);
    let zero_border = if border {
        sampler(
            "zero border",
            wgpu::AddressMode::ClampToBorder,
            Some(wgpu::SamplerBorderColor::TransparentBlack),
        )
    } else {
        sampler(
            "zero border (unsupported)",
            wgpu::AddressMode::ClampToEdge,
            None,
        )
    };
    let clamp_edge = sampler("clamp to edge", wgpu::AddressMode::ClampToEdge, None);
    (zero_border, clamp_edge)
}

impl Features {
    fn new(ctx: &GpuContext) -> Result<Features, RenderError> {
        let (mips_pass, transmittance_pass, lut_pass) = (
            DensityMips::new(ctx)?,
            TransmittanceFields::new(ctx)?,
            PhaseLut::new(ctx)?,
        );
        let (mips, transmittance, phase_lut, stencil) =
            ctx.checked("allocating the feature textures", || {
                let cube = |label, res, levels| {
                    feature_texture(ctx, label, wgpu::TextureDimension::D3, [res; 3], levels)
                };
                let n = sizes::PHASE_LUT_RESOLUTION;
                (
                    cube("density mips", sizes::MIP0_RESOLUTION, sizes::MIP_LEVELS),
                    cube(
                        "transmittance fields",
                        sizes::TRANSMITTANCE_RESOLUTION,
                        sizes::TRANSMITTANCE_LEVELS,
                    ),
                    feature_texture(ctx, "phase LUT", wgpu::TextureDimension::D2, [n, n, 1], 1),
                    {
                        use wgpu::util::DeviceExt;
                        ctx.device
                            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                                label: Some("stencil"),
                                contents: bytemuck::cast_slice(&stencil_points(
                                    &mrpnn_nn::Stencil::mrpnn(),
                                )),
                                usage: wgpu::BufferUsages::UNIFORM,
                            })
                    },
                )
            })?;
        let (zero_border, clamp_edge) = descriptor_samplers(ctx);
        let descriptor_group = ctx.bind_group(
            &DESCRIPTOR_GROUP,
            &[
                wgpu::BindingResource::TextureView(&mips.create_view(&Default::default())),
                wgpu::BindingResource::TextureView(&transmittance.create_view(&Default::default())),
                wgpu::BindingResource::TextureView(&phase_lut.create_view(&Default::default())),
                stencil.as_entire_binding(),
                wgpu::BindingResource::Sampler(&zero_border),
                wgpu::BindingResource::Sampler(&clamp_edge),
            ],
        );
        Ok(Features {
            mips_pass,
            transmittance_pass,
            lut_pass,
            mips,
            transmittance,
            phase_lut,
            descriptor_group,
            mips_key: None,
            transmittance_key: None,
            lut_key: None,
        })
    }
}

/// A volume on the GPU with its feature caches.
pub struct GpuScene {
    volume: VolumeGpu,
    features: Option<Features>,
    counts: RebuildCounts,
}

impl GpuScene {
    /// Uploads `grid` with the default majorant grid; no feature is built yet.
    pub fn new(ctx: &GpuContext, grid: &DenseGrid) -> Result<GpuScene, RenderError> {
        Self::with_majorant(ctx, grid, Majorant::default())
    }

    /// Uploads `grid` with the given majorant.
    pub fn with_majorant(
        ctx: &GpuContext,
        grid: &DenseGrid,
        majorant: Majorant,
    ) -> Result<GpuScene, RenderError> {
        Ok(GpuScene {
            volume: VolumeGpu::upload(ctx, grid, majorant)?,
            features: None,
            counts: RebuildCounts::default(),
        })
    }

    /// Replaces the volume (nothing if it is the same grid); the features follow at the next
    /// update. Returns whether it changed.
    pub fn set_volume(&mut self, ctx: &GpuContext, grid: &DenseGrid) -> Result<bool, RenderError> {
        if self.volume.key() == grid_key(grid) {
            return Ok(false);
        }
        self.volume = VolumeGpu::upload(ctx, grid, self.volume.majorant())?;
        Ok(true)
    }

    /// The volume.
    pub fn volume(&self) -> &VolumeGpu {
        &self.volume
    }

    /// The medium's bind group at `density_scale` (group 0 of the Monte Carlo kernels).
    pub fn medium_group(&self, ctx: &GpuContext, density_scale: f32) -> wgpu::BindGroup {
        self.volume.medium_group(ctx, density_scale)
    }

    /// The feature textures' bind group (group 1 of the MRPNN kernels); an error before the
    /// first update.
    pub fn descriptor_group(&self) -> Result<&wgpu::BindGroup, RenderError> {
        Ok(&self.features()?.descriptor_group)
    }

    fn features(&self) -> Result<&Features, RenderError> {
        self.features.as_ref().ok_or_else(|| {
            RenderError::InvalidParameter(
                "the scene's features are not built yet (call GpuScene::update first)".into(),
            )
        })
    }

    /// Brings every feature up to date for `settings` (see [`Self::update`]).
    pub fn prepare(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
    ) -> Result<Rebuilt, RenderError> {
        self.update(ctx, &FeatureInputs::of(settings))
    }

    /// Rebuilds the features whose inputs changed, in one submit without waiting (later work
    /// on the queue sees them), and says which.
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        inputs: &FeatureInputs,
    ) -> Result<Rebuilt, RenderError> {
        let mut encoder = ctx.encoder();
        let rebuilt = self.encode_update(ctx, &mut encoder, inputs, &mut |_| {})?;
        ctx.submit("the feature passes", encoder)?;
        Ok(rebuilt)
    }

    /// Like [`Self::update`], but each pass in a submit of its own, waited for and timed (for
    /// benchmarks: a pass's time is its encoding, submit and wait).
    pub fn update_timed(
        &mut self,
        ctx: &GpuContext,
        inputs: &FeatureInputs,
    ) -> Result<PassTimes, RenderError> {
        self.ensure_features(ctx)?;
        // Work queued before (uploads) is not a pass's time.
        ctx.wait()?;
        let mut encoder = ctx.encoder();
        let mut durations = Vec::new();
        let mut error = None;
        let mut mark = Instant::now();
        let rebuilt = self.encode_update(ctx, &mut encoder, inputs, &mut |enc| {
            let done = std::mem::replace(enc, ctx.encoder());
            if let Err(e) = ctx.submit("a feature pass", done).and_then(|_| ctx.wait()) {
                error.get_or_insert(e);
            }
            durations.push(mark.elapsed());
            mark = Instant::now();
        })?;
        if let Some(e) = error {
            return Err(e);
        }
        let mut it = durations.into_iter();
        let mut next = |built: bool| if built { it.next() } else { None };
        Ok(PassTimes {
            density_mips: next(rebuilt.density_mips),
            transmittance_fields: next(rebuilt.transmittance_fields),
            phase_lut: next(rebuilt.phase_lut),
        })
    }

    fn ensure_features(&mut self, ctx: &GpuContext) -> Result<(), RenderError> {
        if self.features.is_none() {
            self.features = Some(Features::new(ctx)?);
        }
        Ok(())
    }

    /// Encodes the stale passes into `encoder`, calling `after_pass` after each one.
    fn encode_update(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &FeatureInputs,
        after_pass: &mut dyn FnMut(&mut wgpu::CommandEncoder),
    ) -> Result<Rebuilt, RenderError> {
        let light = inputs.validate()?;
        self.ensure_features(ctx)?;
        let f = self.features.as_mut().expect("made above");
        let mut rebuilt = Rebuilt::default();
        if f.mips_key != Some(self.volume.key()) {
            f.mips_pass.encode(ctx, encoder, &self.volume, &f.mips);
            after_pass(encoder);
            f.mips_key = Some(self.volume.key());
            f.transmittance_key = None;
            self.counts.density_mips += 1;
            rebuilt.density_mips = true;
        }
        let key = TransmittanceKey {
            light: light.map(f32::to_bits),
            density_scale: inputs.density_scale.to_bits(),
        };
        if f.transmittance_key != Some(key) {
            f.transmittance_pass.encode(
                ctx,
                encoder,
                &f.mips,
                light,
                inputs.density_scale,
                &f.transmittance,
                0,
            );
            after_pass(encoder);
            f.transmittance_key = Some(key);
            self.counts.transmittance_fields += 1;
            rebuilt.transmittance_fields = true;
        }
        if f.lut_key != Some(inputs.g.to_bits()) {
            f.lut_pass.encode(ctx, encoder, inputs.g, &f.phase_lut);
            after_pass(encoder);
            f.lut_key = Some(inputs.g.to_bits());
            self.counts.phase_lut += 1;
            rebuilt.phase_lut = true;
        }
        Ok(rebuilt)
    }

    /// How many times each feature has been built.
    pub fn counts(&self) -> RebuildCounts {
        self.counts
    }

    /// Forgets every cache key, so the next update rebuilds everything (for benchmarks).
    pub fn invalidate(&mut self) {
        if let Some(f) = &mut self.features {
            f.mips_key = None;
            f.transmittance_key = None;
            f.lut_key = None;
        }
    }

    /// Reads density mip `level` back (x fastest), for tests and tools.
    pub fn read_density_mip(&self, ctx: &GpuContext, level: u32) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.features()?.mips, level)
    }

    /// Reads transmittance level `level` back (x fastest), for tests and tools.
    pub fn read_transmittance(
        &self,
        ctx: &GpuContext,
        level: u32,
    ) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.features()?.transmittance, level)
    }

    /// Reads the phase LUT back (index `i + 512 * j`), for tests and tools.
    pub fn read_phase_lut(&self, ctx: &GpuContext) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.features()?.phase_lut, 0)
    }

    /// Reads every feature back (for the CPU descriptor twin in tests and tools).
    pub fn read_features(
        &self,
        ctx: &GpuContext,
    ) -> Result<crate::passes::descriptor::FeatureData, RenderError> {
        Ok(crate::passes::descriptor::FeatureData {
            mips: (0..sizes::MIP_LEVELS)
                .map(|l| self.read_density_mip(ctx, l))
                .collect::<Result<_, _>>()?,
            transmittance: (0..sizes::TRANSMITTANCE_LEVELS)
                .map(|l| self.read_transmittance(ctx, l))
                .collect::<Result<_, _>>()?,
            phase_lut: self.read_phase_lut(ctx)?,
        })
    }
}
