//! [`GpuScene`]: one volume on the GPU with the precomputed features of algorithm.md section 2
//! (density mips, transmittance fields, phase LUT), each a cache keyed by its inputs. Every
//! kernel (the MRPNN renderer, the path tracer, the descriptor pass, the label walks) takes a
//! `GpuScene`; every command and the viewer compose one.

use crate::environment::EnvironmentGpu;
use crate::passes::density_mips::DensityMips;
use crate::passes::descriptor::{DESCRIPTOR_GROUP, stencil_points};
use crate::passes::phase_lut::PhaseLut;
use crate::passes::sky_light::{LightSlots, MAX_LIGHT_SLOTS, sky_slots};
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
    /// The lights the transmittance texture holds fields for (slot 0 the sun, 1.. the sky),
    /// and the key of the sky directions built.
    light_slots: wgpu::Buffer,
    slots: u32,
    sky_key: Option<u64>,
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
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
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
    fn new(ctx: &GpuContext, slots: u32) -> Result<Features, RenderError> {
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
                let t = sizes::TRANSMITTANCE_RESOLUTION;
                (
                    cube("density mips", sizes::MIP0_RESOLUTION, sizes::MIP_LEVELS),
                    feature_texture(
                        ctx,
                        "transmittance fields",
                        wgpu::TextureDimension::D3,
                        [t, t, t * slots],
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
        // Bound as a uniform (the descriptor, the resolve) and as read-only storage (the track
        // pass: lavapipe crashed with a second uniform in that pass's group).
        let light_slots = {
            use wgpu::util::DeviceExt;
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("light slots"),
                    contents: bytemuck::bytes_of(&LightSlots::default()),
                    usage: wgpu::BufferUsages::UNIFORM
                        | wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_DST,
                })
        };
        let descriptor_group = ctx.bind_group(
            &DESCRIPTOR_GROUP,
            &[
                wgpu::BindingResource::TextureView(&mips.create_view(&Default::default())),
                wgpu::BindingResource::TextureView(&transmittance.create_view(&Default::default())),
                wgpu::BindingResource::TextureView(&phase_lut.create_view(&Default::default())),
                stencil.as_entire_binding(),
                wgpu::BindingResource::Sampler(&zero_border),
                wgpu::BindingResource::Sampler(&clamp_edge),
                light_slots.as_entire_binding(),
            ],
        );
        Ok(Features {
            light_slots,
            slots,
            sky_key: None,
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
    /// The resolved, uploaded sky and the key of what it was resolved from (the sky, and the
    /// sun it follows).
    environment: Option<(u64, EnvironmentGpu)>,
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
            environment: None,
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

    /// Brings every feature up to date for `settings` (see [`Self::update`]), with the sky: its
    /// environment map and the light slots of its directions with their transmittance fields.
    pub fn prepare(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
    ) -> Result<Rebuilt, RenderError> {
        let k = sky_directions(settings);
        self.ensure_slots(ctx, 1 + k)?;
        self.ensure_environment(ctx, settings)?;
        let mut rebuilt = self.update(ctx, &FeatureInputs::of(settings))?;
        rebuilt.transmittance_fields |= self.update_sky(ctx, settings, k)?;
        Ok(rebuilt)
    }

    /// The sky's bind group (group 2 of the MRPNN track pass); an error before
    /// [`Self::prepare`].
    pub fn environment_group(&self) -> Result<&wgpu::BindGroup, RenderError> {
        self.environment
            .as_ref()
            .map(|(_, e)| &e.group)
            .ok_or_else(|| {
                RenderError::InvalidParameter(
                    "the scene's sky is not resolved yet (call GpuScene::prepare first)".into(),
                )
            })
    }

    /// Resolves and uploads the sky of `settings` unless the one held is for the same sky (and
    /// the same sun, for a sky that follows it).
    fn ensure_environment(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
    ) -> Result<(), RenderError> {
        let key = environment_key(settings);
        if self.environment.as_ref().is_none_or(|(k, _)| *k != key) {
            self.environment = Some((key, EnvironmentGpu::for_settings(ctx, settings)?));
        }
        Ok(())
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
        self.ensure_slots(ctx, 1)
    }

    /// Makes sure the transmittance texture holds at least `slots` lights' fields, remaking
    /// every feature (and so rebuilding them) when it must grow.
    fn ensure_slots(&mut self, ctx: &GpuContext, slots: u32) -> Result<(), RenderError> {
        if self.features.as_ref().is_some_and(|f| f.slots >= slots) {
            return Ok(());
        }
        let limit = ctx.device.limits().max_texture_dimension_3d;
        if sizes::TRANSMITTANCE_RESOLUTION * slots > limit {
            return Err(RenderError::InvalidParameter(format!(
                "{} sky directions need a {}-texel-deep transmittance texture; this adapter allows {limit}",
                slots - 1,
                sizes::TRANSMITTANCE_RESOLUTION * slots
            )));
        }
        self.features = Some(Features::new(ctx, slots)?);
        Ok(())
    }

    /// The light slots' table (group 1 binding 6 of the descriptor, the frame's lights); an
    /// error before the first update.
    pub fn light_slots(&self) -> Result<&wgpu::Buffer, RenderError> {
        Ok(&self.features()?.light_slots)
    }

    /// Builds the `k` sky light slots of `settings` (their directions and transmittance
    /// fields; nothing for `k` 0) if the sky, the direction count or set, the density scale or
    /// the volume changed since; says whether it rebuilt. The features, with room for the
    /// slots, and the environment must be up to date (as [`Self::prepare`] makes them).
    fn update_sky(
        &mut self,
        ctx: &GpuContext,
        settings: &RenderSettings,
        k: u32,
    ) -> Result<bool, RenderError> {
        let key = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            (
                environment_key(settings),
                k,
                settings.sky_seed,
                settings.density_scale.to_bits(),
                self.volume.key(),
            )
                .hash(&mut h);
            h.finish()
        };
        if self.features.as_ref().and_then(|f| f.sky_key) == Some(key) {
            return Ok(false);
        }
        let slots = match (&self.environment, k) {
            (Some((_, e)), 1..) => sky_slots(&e.environment, k, sky_shift(settings.sky_seed)),
            _ => LightSlots::default(),
        };
        let f = self.features.as_mut().expect("made by prepare");
        let mut encoder = ctx.encoder();
        for s in 1..=slots.sky_count {
            f.transmittance_pass.encode(
                ctx,
                &mut encoder,
                &f.mips,
                slots.slots[s as usize].direction,
                settings.density_scale,
                &f.transmittance,
                s,
            );
        }
        ctx.queue
            .write_buffer(&f.light_slots, 0, bytemuck::bytes_of(&slots));
        ctx.submit("the sky's transmittance fields", encoder)?;
        f.sky_key = Some(key);
        Ok(true)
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
        let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level) as usize;
        let mut v = readback::read_r32f_level(ctx, &self.features()?.transmittance, level)?;
        // Slot 0 (the sun's fields) is the first res^3 values of the stacked level.
        v.truncate(res * res * res);
        Ok(v)
    }

    /// Reads the phase LUT back (index `i + 512 * j`), for tests and tools.
    pub fn read_phase_lut(&self, ctx: &GpuContext) -> Result<Vec<f32>, RenderError> {
        readback::read_r32f_level(ctx, &self.features()?.phase_lut, 0)
    }

    /// Installs `texels` (index `i + 512 * j`, as [`Self::read_phase_lut`] returns them from a
    /// scene that built the LUT at the same `g`) as the phase LUT for `g`, so the next update
    /// at `g` skips the phase LUT pass. Data generation builds each g's LUT once this way and
    /// reuses it across volumes (the pass takes seconds on lavapipe). The texels are not
    /// checked against `g`: they are the caller's to match.
    pub fn load_phase_lut(
        &mut self,
        ctx: &GpuContext,
        g: f32,
        texels: &[f32],
    ) -> Result<(), RenderError> {
        let n = sizes::PHASE_LUT_RESOLUTION;
        if !(g.is_finite() && g.abs() < 1.0) {
            return Err(RenderError::InvalidParameter(format!(
                "phase LUT g {g}: must be in (-1, 1)"
            )));
        }
        if texels.len() != (n * n) as usize {
            return Err(RenderError::InvalidParameter(format!(
                "a phase LUT is {n} x {n} texels; got {} values",
                texels.len()
            )));
        }
        if let Some(i) = texels.iter().position(|t| !t.is_finite()) {
            return Err(RenderError::InvalidParameter(format!(
                "phase LUT texel {i} is {}: texels must be finite",
                texels[i]
            )));
        }
        self.ensure_features(ctx)?;
        let f = self.features.as_mut().expect("made above");
        crate::volume::write_r32f(ctx, &f.phase_lut, [n, n, 1], texels);
        f.lut_key = Some(g.to_bits());
        Ok(())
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

/// The Cranley-Patterson shift of the sky's stratified directions for a seed: seed 0 is a fixed
/// shift (renders are reproducible); the seeds walk the R2 sequence from it.
fn sky_shift(seed: u32) -> [f32; 2] {
    let (a1, a2) = (0.754_877_7f64, 0.569_840_3f64);
    let s = seed as f64;
    [
        (0.25 + a1 * s).fract() as f32,
        (0.625 + a2 * s).fract() as f32,
    ]
}

/// Sky directions the network predicts for under `settings` (0 for a dark sky).
fn sky_directions(settings: &RenderSettings) -> u32 {
    if settings.sky.is_dark() {
        0
    } else {
        settings.sky_directions.min(MAX_LIGHT_SLOTS as u32 - 1)
    }
}

/// The key of what a render's resolved environment depends on: the sky and, for the daylight
/// sky, the sun.
fn environment_key(settings: &RenderSettings) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    sky_hash(&settings.sky, &mut h);
    if settings.sky.follows_sun() {
        settings.sun_direction.map(f32::to_bits).hash(&mut h);
    }
    h.finish()
}

/// Hashes what a sky's radiance depends on (a map in memory by its address).
fn sky_hash(sky: &mrpnn_sky::Sky, h: &mut impl std::hash::Hasher) {
    use mrpnn_sky::SkySource;
    use std::hash::Hash;
    match &sky.source {
        SkySource::Constant(c) => (0u8, c.map(f32::to_bits)).hash(h),
        SkySource::Daylight { turbidity } => (1u8, turbidity.to_bits()).hash(h),
        SkySource::File(p) => {
            let modified = std::fs::metadata(p).and_then(|m| m.modified()).ok();
            (2u8, p, modified).hash(h)
        }
        SkySource::Map(m) => (3u8, std::sync::Arc::as_ptr(m) as usize).hash(h),
    }
    (sky.intensity.to_bits(), sky.rotation_degrees.to_bits()).hash(h);
}
