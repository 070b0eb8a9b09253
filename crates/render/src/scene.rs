//! [`GpuScene`]: one volume on the GPU with its lights and the precomputed features of
//! algorithm.md section 2 (density mips, transmittance fields, phase LUT), each a cache keyed by
//! its inputs and brought up to date by one call, [`GpuScene::prepare`]. Every kernel (the
//! MRPNN renderer, the path tracer, the descriptor pass, the label walks) takes a `GpuScene`;
//! every command and the viewer compose one.

use crate::features::{FeatureInputs, Features, RebuildCounts, Rebuilt, SkyFields};
#[cfg(doc)]
use crate::features::{density_mips, phase_lut, transmittance_fields};
use crate::gpu::bind::Group;
use crate::gpu::readback;
use crate::gpu::recorder::{PassTimes, Recorder};
use crate::shared::lights::LightsGpu;
use crate::shared::medium::MediumSource;
use crate::shared::sky_directions::{SkyDraw, sky_directions, sky_shift};
use crate::{GpuContext, Majorant, RenderError, RenderSettings, VolumeGpu, sizes};
use mrpnn_sky::Sky;

/// Everything the scene's GPU products depend on besides the volume.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneInputs {
    /// The sun and the medium's inputs of the features.
    pub features: FeatureInputs,
    /// The sky (the environment, and the directions the network predicts for).
    pub sky: Sky,
    /// Sky directions the network predicts for (see [`RenderSettings::sky_directions`]).
    pub sky_directions: u32,
    /// Which stratified set of sky directions.
    pub sky_seed: u32,
}

impl From<&RenderSettings> for SceneInputs {
    fn from(settings: &RenderSettings) -> SceneInputs {
        SceneInputs {
            features: FeatureInputs::of(settings),
            sky: settings.sky.clone(),
            sky_directions: sky_directions(settings),
            sky_seed: settings.sky_seed,
        }
    }
}

/// The sun's features only, under a dark sky.
impl From<&FeatureInputs> for SceneInputs {
    fn from(features: &FeatureInputs) -> SceneInputs {
        SceneInputs::from(*features)
    }
}

/// The sun's features only, under a dark sky.
impl From<FeatureInputs> for SceneInputs {
    fn from(features: FeatureInputs) -> SceneInputs {
        SceneInputs {
            features,
            sky: Sky::constant([0.0; 3]),
            sky_directions: 0,
            sky_seed: 0,
        }
    }
}

/// What a scene is prepared for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Products {
    /// The path tracer and the label walks: the medium and the lights.
    Reference,
    /// MRPNN and the descriptor: the lights and every feature too.
    Mrpnn,
}

/// A volume on the GPU with its feature caches.
pub struct GpuScene {
    volume: VolumeGpu,
    features: Option<Features>,
    counts: RebuildCounts,
    /// The resolved, uploaded lights and the key of what the sky was resolved from (the sky,
    /// and the sun it follows).
    lights: Option<(u64, LightsGpu)>,
}

impl GpuScene {
    /// Uploads `grid` with the default majorant grid; no feature is built yet.
    pub fn new(ctx: &GpuContext, grid: &impl MediumSource) -> Result<GpuScene, RenderError> {
        Self::with_majorant(ctx, grid, Majorant::default())
    }

    /// Uploads `grid` with the given majorant.
    pub fn with_majorant(
        ctx: &GpuContext,
        grid: &impl MediumSource,
        majorant: Majorant,
    ) -> Result<GpuScene, RenderError> {
        Ok(GpuScene {
            volume: VolumeGpu::upload(ctx, grid, majorant)?,
            features: None,
            lights: None,
            counts: RebuildCounts::default(),
        })
    }

    /// Replaces the volume (nothing if it is the same grid); the features follow at the next
    /// preparation. Returns whether it changed.
    pub fn set_volume(
        &mut self,
        ctx: &GpuContext,
        grid: &impl MediumSource,
    ) -> Result<bool, RenderError> {
        let key = grid.key();
        if self.volume.key() == key {
            return Ok(false);
        }
        self.volume = VolumeGpu::upload_keyed(ctx, grid, self.volume.majorant(), key)?;
        Ok(true)
    }

    /// The volume.
    pub fn volume(&self) -> &VolumeGpu {
        &self.volume
    }

    /// The medium's bind group at `density_scale`.
    pub fn medium_group(&self, ctx: &GpuContext, density_scale: f32) -> Group {
        self.volume.medium_group(ctx, density_scale)
    }

    /// The feature textures' bind group; an error before the first MRPNN preparation.
    pub fn features_group(&self) -> Result<&Group, RenderError> {
        Ok(&self.features()?.group)
    }

    fn features(&self) -> Result<&Features, RenderError> {
        self.features.as_ref().ok_or_else(|| {
            RenderError::InvalidParameter(
                "the scene's features are not built yet (call GpuScene::prepare with \
                 Products::Mrpnn first)"
                    .into(),
            )
        })
    }

    /// The lights' bind group; an error before the first preparation.
    pub fn lights_group(&self) -> Result<&Group, RenderError> {
        self.lights.as_ref().map(|(_, l)| &l.group).ok_or_else(|| {
            RenderError::InvalidParameter(
                "the scene's lights are not resolved yet (call GpuScene::prepare first)".into(),
            )
        })
    }

    /// Brings what `products` need up to date for `inputs` (a [`RenderSettings`], or the sun's
    /// [`FeatureInputs`] alone): the lights (the environment and its light slots), and for
    /// MRPNN the features, the sky's light slots and their fields. Rebuilds only what changed,
    /// in one submit without waiting (later work on the queue sees it), and says what.
    pub fn prepare(
        &mut self,
        ctx: &GpuContext,
        inputs: impl Into<SceneInputs>,
        products: Products,
    ) -> Result<Rebuilt, RenderError> {
        let (rebuilt, _) = self.prepare_with(ctx, &inputs.into(), products, Recorder::new(ctx))?;
        Ok(rebuilt)
    }

    /// [`Self::prepare`], timed by [`Recorder::timed`] (for benchmarks): the rebuilt passes'
    /// times under their names ([`density_mips::PASS`], [`transmittance_fields::PASS`],
    /// [`phase_lut::PASS`]).
    pub fn prepare_timed(
        &mut self,
        ctx: &GpuContext,
        inputs: impl Into<SceneInputs>,
        products: Products,
    ) -> Result<(Rebuilt, PassTimes), RenderError> {
        let inputs = inputs.into();
        // Uploading new lights is no pass's time.
        self.ensure_lights(ctx, &inputs)?;
        self.prepare_with(ctx, &inputs, products, Recorder::timed(ctx)?)
    }

    fn prepare_with(
        &mut self,
        ctx: &GpuContext,
        inputs: &SceneInputs,
        products: Products,
        mut rec: Recorder,
    ) -> Result<(Rebuilt, PassTimes), RenderError> {
        let light = inputs.features.validate()?;
        self.ensure_lights(ctx, inputs)?;
        let mut rebuilt = Rebuilt::default();
        if products == Products::Mrpnn {
            self.ensure_slots(ctx, 1 + inputs.sky_directions)?;
            let f = self.features.as_mut().expect("made by ensure_slots");
            rebuilt = f.record_sun(ctx, &mut rec, &self.volume, &inputs.features, light);
            self.counts.density_mips += rebuilt.density_mips as u32;
            self.counts.transmittance_fields += rebuilt.transmittance_fields as u32;
            self.counts.phase_lut += rebuilt.phase_lut as u32;
            rebuilt.transmittance_fields |= self.record_sky(ctx, &mut rec, inputs);
        }
        Ok((rebuilt, rec.submit("the feature passes")?))
    }

    /// Resolves and uploads the lights of `inputs` unless the ones held are for the same sky
    /// (and the same sun, for a sky that follows it).
    fn ensure_lights(&mut self, ctx: &GpuContext, inputs: &SceneInputs) -> Result<(), RenderError> {
        let key = environment_key(&inputs.sky, inputs.features.light);
        if self.lights.as_ref().is_none_or(|(k, _)| *k != key) {
            let environment = inputs
                .sky
                .environment(inputs.features.light)
                .map_err(|e| RenderError::InvalidParameter(e.to_string()))?;
            self.lights = Some((key, LightsGpu::upload(ctx, environment)?));
            // New lights hold no sky slots yet (the fields built may still serve).
            if let Some(f) = &mut self.features {
                f.sky_table_key = None;
            }
        }
        Ok(())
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

    /// Brings the sky's light slots up to date for `inputs` (`k = inputs.sky_directions`
    /// directions drawn from the lights' environment, kept while a daylight sky's sun moves
    /// within [`REDRAW_DEGREES`](crate::shared::sky_directions::REDRAW_DEGREES); none for `k`
    /// 0): the slots' table, and the transmittance fields of each slot whose direction, density
    /// scale or volume changed since its fields were built (an intensity alone changes the
    /// table, not the fields). Says whether it rebuilt fields. The features, with room for the
    /// slots, and the lights must be up to date.
    fn record_sky(&mut self, ctx: &GpuContext, rec: &mut Recorder, inputs: &SceneInputs) -> bool {
        use std::hash::{Hash, Hasher};
        let k = inputs.sky_directions;
        let hash = |what: &dyn Fn(&mut std::collections::hash_map::DefaultHasher)| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            what(&mut h);
            h.finish()
        };
        // The directions follow the sky (less its sun), K and the seed; the table a followed
        // sun's direction too.
        let draw_key = hash(&|h| {
            sky_hash(&inputs.sky, h);
            (k, inputs.sky_seed).hash(h);
        });
        let sun = inputs.sky.follows_sun().then_some(inputs.features.light);
        let table_key = hash(&|h| (draw_key, sun.map(|s| s.map(f32::to_bits))).hash(h));
        let (scale, volume) = (inputs.features.density_scale, self.volume.key());
        let f = self.features.as_mut().expect("made by prepare");
        let (_, lights) = self.lights.as_ref().expect("made by prepare");
        let current = |s: &SkyFields| s.volume == volume && s.density_scale == scale.to_bits();
        if f.sky_table_key == Some(table_key) && f.sky_fields.iter().all(current) {
            return false;
        }
        if !f.sky_draw.as_ref().is_some_and(|d| d.serves(draw_key, sun)) {
            let shift = sky_shift(inputs.sky_seed);
            f.sky_draw = Some(SkyDraw::new(&lights.environment, k, shift, draw_key, sun));
        }
        let slots = f
            .sky_draw
            .as_ref()
            .expect("drawn above")
            .slots(&lights.environment);
        let mut rebuilt = false;
        let unbuilt = SkyFields {
            direction: [f32::NAN; 3],
            volume: 0,
            density_scale: 0,
        };
        f.sky_fields.resize(slots.sky_count as usize, unbuilt);
        let textures = (&f.optical_depth, &f.transmittance);
        for (i, built) in f.sky_fields.iter_mut().enumerate() {
            let direction = slots.slots[i + 1].direction;
            let slot = i as u32 + 1;
            let same_depths = built.volume == volume
                && (0..3).all(|a| (built.direction[a] - direction[a]).abs() <= SAME_DIRECTION);
            if !same_depths {
                let mips = &f.mips;
                f.transmittance_pass
                    .record(ctx, rec, mips, direction, scale, textures, slot);
                self.counts.sky_optical_depths += 1;
                built.direction = direction;
                rebuilt = true;
            } else if built.density_scale != scale.to_bits() {
                f.transmittance_pass
                    .record_extinction(ctx, rec, scale, textures, slot);
                rebuilt = true;
            }
            (built.volume, built.density_scale) = (volume, scale.to_bits());
        }
        lights.set_slots(ctx, &slots);
        f.sky_table_key = Some(table_key);
        rebuilt
    }

    /// How many times each feature has been built.
    pub fn counts(&self) -> RebuildCounts {
        self.counts
    }

    /// Forgets every cache key, so the next preparation rebuilds everything (for benchmarks).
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
    /// scene that built the LUT at the same `g`) as the phase LUT for `g`, so the next
    /// preparation at `g` skips the phase LUT pass. Data generation builds each g's LUT once this way and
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
        self.ensure_slots(ctx, 1)?;
        let f = self.features.as_mut().expect("made above");
        f.install_phase_lut(ctx, g, texels);
        Ok(())
    }

    /// Reads every feature back (for the CPU descriptor twin in tests and tools).
    pub fn read_features(
        &self,
        ctx: &GpuContext,
    ) -> Result<crate::mrpnn::descriptor_twin::FeatureData, RenderError> {
        Ok(crate::mrpnn::descriptor_twin::FeatureData {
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

/// Directions closer than this per component share transmittance fields (a sky whose intensity
/// alone changed draws the same directions, to rounding).
const SAME_DIRECTION: f32 = 1e-6;

/// The key of what a resolved environment depends on: the sky and, for the daylight sky, the
/// sun.
fn environment_key(sky: &Sky, sun: [f32; 3]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    sky_hash(sky, &mut h);
    if sky.follows_sun() {
        sun.map(f32::to_bits).hash(&mut h);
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
