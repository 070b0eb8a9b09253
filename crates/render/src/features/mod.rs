//! The precomputed features of algorithm.md section 2 and their passes: density mips
//! ([`density_mips`]), transmittance fields ([`transmittance_fields`]) and the phase LUT (its
//! Legendre series on the host, [`phase_series`], or the quadrature pass, [`phase_lut`]), each
//! with its CPU twin; [`Features`] holds the textures, the passes and the
//! descriptor's bind group over them, with the key of what each was built from.

pub mod density_mips;
pub mod lookups;
pub mod phase_lut;
pub mod phase_series;
pub mod transmittance_fields;

use crate::gpu::bind::Group;
use crate::gpu::recorder::Recorder;
use crate::mrpnn::stencil::{FeaturesBindings, StencilPoint, camera_phases, stencil_points};
use crate::shared::medium::write_r32f;
use crate::shared::sky_directions::SkyDraw;
use crate::{GpuContext, RenderError, RenderSettings, VolumeGpu, sizes};
use density_mips::DensityMips;
use phase_lut::{PhaseLut, PhaseLutParams, phase_lut_nodes};
use transmittance_fields::TransmittanceFields;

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
    /// Sky light slots' optical depths built (one per slot and build; a daylight sun's move
    /// within its limit builds none, algorithm.md section 6).
    pub sky_optical_depths: u32,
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

/// What a light slot's transmittance fields were built from: the optical depths from the
/// light's direction (and the mips), the fields from those and the density scale.
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct TransmittanceKey {
    pub(crate) light: [u32; 3],
    pub(crate) density_scale: u32,
}

impl TransmittanceKey {
    pub(crate) fn new(light: [f32; 3], density_scale: f32) -> TransmittanceKey {
        TransmittanceKey {
            light: light.map(f32::to_bits),
            density_scale: density_scale.to_bits(),
        }
    }
}

/// What a sky light slot's transmittance fields were built from.
#[derive(Clone, Copy)]
pub(crate) struct SkyFields {
    /// The slot's direction (its optical depths').
    pub(crate) direction: [f32; 3],
    /// The key of the volume (the optical depths').
    pub(crate) volume: u64,
    /// The density scale's bits (the fields').
    pub(crate) density_scale: u32,
}

/// The feature textures, the passes that fill them and the descriptor bind group over them;
/// made on the first MRPNN preparation (a scene only the path tracer uses never allocates
/// them).
pub(crate) struct Features {
    /// The lights the transmittance texture holds fields for (slot 0 the sun, 1.. the sky).
    pub(crate) slots: u32,
    /// The key of the sky's light slot table last written.
    pub(crate) sky_table_key: Option<u64>,
    /// Per sky slot (1..), what its fields were built from.
    pub(crate) sky_fields: Vec<SkyFields>,
    /// The sky's directions as last drawn.
    pub(crate) sky_draw: Option<SkyDraw>,
    pub(crate) mips_pass: DensityMips,
    pub(crate) transmittance_pass: TransmittanceFields,
    pub(crate) lut_pass: PhaseLut,
    pub(crate) mips: wgpu::Texture,
    /// The transmittance fields' optical depths, laid out as `transmittance`.
    pub(crate) optical_depth: wgpu::Texture,
    pub(crate) transmittance: wgpu::Texture,
    pub(crate) phase_lut: wgpu::Texture,
    /// The stencil's points and the LUT toward the camera at each (see [`camera_phases`]).
    points: Vec<StencilPoint>,
    camera_phase: wgpu::Buffer,
    pub(crate) group: Group,
    /// Key of the volume the mips were built from.
    pub(crate) mips_key: Option<u64>,
    pub(crate) transmittance_key: Option<TransmittanceKey>,
    pub(crate) lut_key: Option<u32>,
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
        lookups::linear_sampler(ctx, label, address_mode, border_color)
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
    pub(crate) fn new(ctx: &GpuContext, slots: u32) -> Result<Features, RenderError> {
        let (mips_pass, transmittance_pass, lut_pass) = (
            DensityMips::new(ctx)?,
            TransmittanceFields::new(ctx)?,
            PhaseLut::new(ctx)?,
        );
        let points = stencil_points(&mrpnn_nn::Stencil::mrpnn());
        let (mips, (optical_depth, transmittance), phase_lut, stencil) =
            ctx.checked("allocating the feature textures", || {
                let cube = |label, res, levels| {
                    feature_texture(ctx, label, wgpu::TextureDimension::D3, [res; 3], levels)
                };
                let n = sizes::PHASE_LUT_RESOLUTION;
                let t = sizes::TRANSMITTANCE_RESOLUTION;
                let fields = |label| {
                    feature_texture(
                        ctx,
                        label,
                        wgpu::TextureDimension::D3,
                        [t, t, t * slots],
                        sizes::TRANSMITTANCE_LEVELS,
                    )
                };
                (
                    cube("density mips", sizes::MIP0_RESOLUTION, sizes::MIP_LEVELS),
                    (
                        fields("transmittance optical depths"),
                        fields("transmittance fields"),
                    ),
                    feature_texture(ctx, "phase LUT", wgpu::TextureDimension::D2, [n, n, 1], 1),
                    {
                        use wgpu::util::DeviceExt;
                        ctx.device
                            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                                label: Some("stencil"),
                                contents: bytemuck::cast_slice(&points),
                                usage: wgpu::BufferUsages::UNIFORM,
                            })
                    },
                )
            })?;
        let (zero_border, clamp_edge) = descriptor_samplers(ctx);
        let camera_phase = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera phases"),
            size: (points.len().div_ceil(4) * 16) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = ctx.group(FeaturesBindings {
            mips: &mips.create_view(&Default::default()),
            transmittance: &transmittance.create_view(&Default::default()),
            phase_lut: &phase_lut.create_view(&Default::default()),
            stencil: &stencil,
            camera_phase: &camera_phase,
            zero_border: &zero_border,
            clamp_edge: &clamp_edge,
        });
        Ok(Features {
            slots,
            sky_table_key: None,
            sky_fields: Vec::new(),
            sky_draw: None,
            mips_pass,
            transmittance_pass,
            lut_pass,
            mips,
            optical_depth,
            transmittance,
            phase_lut,
            points,
            camera_phase,
            group,
            mips_key: None,
            transmittance_key: None,
            lut_key: None,
        })
    }

    /// Records the stale sun features' passes and says which.
    pub(crate) fn record_sun(
        &mut self,
        ctx: &GpuContext,
        rec: &mut Recorder,
        volume: &VolumeGpu,
        inputs: &FeatureInputs,
        light: [f32; 3],
    ) -> Rebuilt {
        let f = self;
        let mut rebuilt = Rebuilt::default();
        if f.mips_key != Some(volume.key()) {
            f.mips_pass.record(ctx, rec, volume, &f.mips);
            f.mips_key = Some(volume.key());
            f.transmittance_key = None;
            rebuilt.density_mips = true;
        }
        let key = TransmittanceKey::new(light, inputs.density_scale);
        let textures = (&f.optical_depth, &f.transmittance);
        match f.transmittance_key {
            Some(built) if built == key => {}
            Some(built) if built.light == key.light => {
                f.transmittance_pass
                    .record_extinction(ctx, rec, inputs.density_scale, textures, 0);
                rebuilt.transmittance_fields = true;
            }
            _ => {
                let (mips, scale) = (&f.mips, inputs.density_scale);
                f.transmittance_pass
                    .record(ctx, rec, mips, light, scale, textures, 0);
                rebuilt.transmittance_fields = true;
            }
        }
        f.transmittance_key = Some(key);
        if f.lut_key != Some(inputs.g.to_bits()) {
            // The Legendre series on the host where it has the orders (|g| to about 0.98),
            // else the quadrature pass.
            match rec.host(phase_lut::PASS, || phase_series::phase_lut(inputs.g)) {
                Some(texels) => f.install_phase_lut(ctx, inputs.g, &texels),
                None => {
                    f.lut_pass.record(ctx, rec, inputs.g, &f.phase_lut);
                    // The few texels the camera's lookups read, by the pass's CPU twin.
                    let (params, nodes) = (PhaseLutParams::new(inputs.g), phase_lut_nodes());
                    let camera = camera_phases(&f.points, |i, j| {
                        phase_lut::phase_lut_texel(&params, &nodes, i as u32, j as u32)
                    });
                    f.set_camera_phases(ctx, inputs.g, &camera);
                }
            }
            rebuilt.phase_lut = true;
        }
        rebuilt
    }

    /// Installs `texels` (index `i + 512 * j`) as the phase LUT for `g`: the texture, the
    /// camera's table read from the same texels, and the key.
    pub(crate) fn install_phase_lut(&mut self, ctx: &GpuContext, g: f32, texels: &[f32]) {
        let n = sizes::PHASE_LUT_RESOLUTION;
        write_r32f(ctx, &self.phase_lut, [n, n, 1], texels);
        let camera = camera_phases(&self.points, |i, j| texels[i + n as usize * j]);
        self.set_camera_phases(ctx, g, &camera);
    }

    /// Writes the camera's table of the LUT for `g` (built or being built) and keys the LUT.
    fn set_camera_phases(&mut self, ctx: &GpuContext, g: f32, camera: &[[f32; 4]]) {
        ctx.queue
            .write_buffer(&self.camera_phase, 0, bytemuck::cast_slice(camera));
        self.lut_key = Some(g.to_bits());
    }
}
