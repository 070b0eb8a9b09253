//! [`Generator`]: the GPU state gen-data keeps between units, and the two kinds of unit it
//! makes: a (volume, group) of the data set ([`Generator::run_unit`]) and one view of a render
//! ([`Generator::run_view`]).

use crate::DatagenError;
use crate::config::{DatasetConfig, Unit};
use crate::labels::{Labelled, Labeller, UnitReport};
use crate::sampling::{Rng, draw_g, group_parameters, roll, sample_points};
use crate::shards::config_fingerprint;
use crate::volumes::{self, VolumeSpec};
use mrpnn_render::{
    CollisionRay, DescriptorPass, FeatureInputs, GpuContext, GpuScene, LabelWalker, PointQuery,
    Products, WalkSettings,
};
use std::collections::HashMap;

/// Rays per pixel side of a view cell ([`Generator::run_view`]): each pixel is cut into
/// 3 x 3 strata with one jittered ray each, so a 40-px view gives enough points where the
/// medium covers a fifth of the image.
pub const VIEW_STRATA: u32 = 3;

/// One view to label with [`Generator::run_view`]: a light, a g and the camera of a render.
#[derive(Clone, Copy, Debug)]
pub struct ViewCell {
    /// Index of the cell within its volume (selects its random streams).
    pub index: u32,
    /// Unit vector toward the sun.
    pub light: [f32; 3],
    /// Henyey-Greenstein asymmetry.
    pub g: f32,
    /// The render's camera.
    pub camera: mrpnn_render::settings::Camera,
    /// Side of the (square) image, pixels.
    pub size: u32,
}

fn split_name(split: volumes::Split) -> String {
    serde_json::to_value(split)
        .expect("serialises")
        .as_str()
        .unwrap_or("train")
        .to_string()
}

/// The GPU state gen-data keeps between units.
pub struct Generator {
    walker: LabelWalker,
    descriptors: DescriptorPass,
    current: Option<(String, GpuScene)>,
    /// Phase LUTs built so far, by g's bits (kept only when the ranges' `g_step` bounds how
    /// many; used for any config, since a LUT depends on g alone).
    phase_luts: HashMap<u32, Vec<f32>>,
    /// Label queries per dispatch (bounds a dispatch's run time and memory).
    pub batch: usize,
}

impl Generator {
    /// Compiles the kernels.
    pub fn new(ctx: &GpuContext) -> Result<Generator, DatagenError> {
        Ok(Generator {
            walker: LabelWalker::new(ctx)?,
            descriptors: DescriptorPass::new(ctx)?,
            current: None,
            phase_luts: HashMap::new(),
            batch: 64,
        })
    }

    /// How many phase LUTs the generator holds for reuse (distinct g values met so far when the
    /// ranges' `g_step` is positive; 0 otherwise).
    pub fn phase_luts_held(&self) -> usize {
        self.phase_luts.len()
    }

    /// Builds `name` at the config's resolution into `self.current` unless it is there.
    fn load_volume(
        &mut self,
        ctx: &GpuContext,
        config: &DatasetConfig,
        name: &str,
    ) -> Result<&'static VolumeSpec, DatagenError> {
        let spec = volumes::by_name(name)
            .ok_or_else(|| DatagenError::Invalid(format!("unknown volume {name:?}")))?;
        if self.current.as_ref().map(|c| c.0.as_str()) != Some(name) {
            let grid = spec.build(config.resolution);
            self.current = Some((name.to_string(), GpuScene::new(ctx, &grid)?));
        }
        Ok(spec)
    }

    /// Makes the shard of one view cell of `config.volumes[volume]`: the first collisions of
    /// the camera's rays through a `cell.size`^2 image, [`VIEW_STRATA`]^2 jittered rays per
    /// pixel (rays that miss the medium give no point), labelled at the config's density scale
    /// (`ranges.density_scale[0]`), walks and collision cap. These are the points a render of
    /// that view evaluates the network at, so a network's mean prediction over their labels
    /// tracks the render's brightness of multiple scattering. `progress` as for `run_unit`.
    pub fn run_view(
        &mut self,
        ctx: &GpuContext,
        config: &DatasetConfig,
        volume: usize,
        cell: &ViewCell,
        mut progress: impl FnMut(usize),
    ) -> Result<(Vec<u8>, UnitReport), DatagenError> {
        let started = std::time::Instant::now();
        let name = config
            .volumes
            .get(volume)
            .ok_or_else(|| DatagenError::Invalid(format!("volume index {volume} out of range")))?;
        let spec = self.load_volume(ctx, config, name)?;
        let scene = &mut self.current.as_mut().expect("set above").1;
        let density_scale = config.ranges.density_scale[0];
        let inputs = FeatureInputs {
            light: cell.light,
            density_scale,
            g: cell.g,
        };
        scene.prepare(ctx, inputs, Products::Mrpnn)?;
        let mut rng = Rng::new(config.seed, volume as u64, cell.index as u64, 0);
        let n = VIEW_STRATA;
        let side = cell.size * n;
        let mut rays = Vec::with_capacity((side * side) as usize);
        for y in 0..side {
            for x in 0..side {
                let (px, py) = (x as f32 + rng.uniform(), y as f32 + rng.uniform());
                rays.push(CollisionRay {
                    origin: cell.camera.origin,
                    id: y * side + x,
                    direction: cell
                        .camera
                        .ray(cell.size, cell.size, px / n as f32, py / n as f32),
                    _pad: 0,
                });
            }
        }
        let seed = (config.seed as u32) ^ cell.index.wrapping_mul(0x9E37_79B9);
        let hits = self
            .walker
            .first_collisions(ctx, scene, density_scale, &rays, seed)?;
        let points: Vec<PointQuery> = rays
            .iter()
            .zip(hits)
            .filter_map(|(ray, t)| {
                let t = t?;
                let u = [0, 1, 2].map(|a| ray.origin[a] + t * ray.direction[a]);
                Some(PointQuery::new(
                    u,
                    ray.direction,
                    roll(&mut rng, ray.direction),
                ))
            })
            .collect();
        let walk = WalkSettings {
            sun_direction: cell.light,
            density_scale,
            walks: config.walks,
            max_orders: config.max_orders,
            walk_albedo: 1.0,
            seed: seed ^ 0x5EED,
        };
        let mut labelled = Labelled::default();
        let mut report = UnitReport::default();
        let labeller = Labeller {
            walker: &self.walker,
            descriptors: &self.descriptors,
            batch: self.batch,
        };
        labeller.label(
            ctx,
            scene,
            (&inputs, &walk),
            &points,
            0,
            &mut labelled,
            &mut report,
            &mut progress,
        )?;
        let mut meta = HashMap::new();
        meta.insert("volume".to_string(), name.clone());
        meta.insert("split".to_string(), split_name(spec.split));
        meta.insert("group".to_string(), cell.index.to_string());
        meta.insert("light".to_string(), format!("{:?}", cell.light));
        meta.insert("density_scale".to_string(), density_scale.to_string());
        meta.insert("config".to_string(), config_fingerprint(config));
        report.seconds = started.elapsed().as_secs_f64();
        Ok((labelled.into_shard(meta), report))
    }

    /// Makes one unit's shard bytes. `progress(points_done)` is called after each label batch.
    pub fn run_unit(
        &mut self,
        ctx: &GpuContext,
        config: &DatasetConfig,
        unit: Unit,
        mut progress: impl FnMut(usize),
    ) -> Result<(Vec<u8>, UnitReport), DatagenError> {
        let started = std::time::Instant::now();
        let name = &config.volumes[unit.volume as usize];
        let spec = self.load_volume(ctx, config, name)?;
        let scene = &mut self.current.as_mut().expect("set above").1;
        let (light, density_scale) = group_parameters(config, unit);
        let walk = WalkSettings {
            sun_direction: light,
            density_scale,
            walks: config.walks,
            max_orders: config.max_orders,
            walk_albedo: 1.0,
            seed: (config.seed as u32) ^ 0x5EED,
        };
        let mut labelled = Labelled::default();
        let mut report = UnitReport::default();
        for gi in 0..config.g_per_group {
            let mut rng = Rng::new(
                config.seed,
                unit.volume as u64,
                unit.group as u64,
                1 + gi as u64,
            );
            let g = draw_g(&mut rng, &config.ranges);
            let inputs = FeatureInputs {
                light,
                density_scale,
                g,
            };
            // A held LUT is right for its g whatever the config; LUTs are kept only with a step.
            let held = self.phase_luts.get(&g.to_bits());
            if let Some(texels) = held {
                scene.load_phase_lut(ctx, g, texels)?;
            }
            let built_here = held.is_none();
            scene.prepare(ctx, inputs, Products::Mrpnn)?;
            if config.ranges.g_step > 0.0 && built_here {
                self.phase_luts
                    .insert(g.to_bits(), scene.read_phase_lut(ctx)?);
            }
            let id_base =
                ((unit.volume * config.groups_per_volume + unit.group) * config.g_per_group + gi)
                    .wrapping_mul(config.points_per_g);
            let (points, later) = sample_points(
                ctx,
                &self.walker,
                scene,
                &inputs,
                config,
                &mut rng,
                id_base ^ (config.seed as u32),
            )?;
            report.later_vertices += later;
            let labeller = Labeller {
                walker: &self.walker,
                descriptors: &self.descriptors,
                batch: self.batch,
            };
            labeller.label(
                ctx,
                scene,
                (&inputs, &walk),
                &points,
                id_base,
                &mut labelled,
                &mut report,
                &mut progress,
            )?;
        }
        let mut meta = HashMap::new();
        meta.insert("volume".to_string(), name.clone());
        meta.insert("split".to_string(), split_name(spec.split));
        meta.insert("group".to_string(), unit.group.to_string());
        meta.insert("light".to_string(), format!("{light:?}"));
        meta.insert("density_scale".to_string(), density_scale.to_string());
        meta.insert("config".to_string(), config_fingerprint(config));
        report.seconds = started.elapsed().as_secs_f64();
        let bytes = labelled.into_shard(meta);
        Ok((bytes, report))
    }
}
