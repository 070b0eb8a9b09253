//! Training data for the network (algorithm.md section 7): points from delta-tracking walks of camera
//! rays, parameters drawn over documented ranges, descriptors from the render kernel's point
//! mode, labels from GPU random walks with per-order sums, written as safetensors shards with a
//! manifest.
//!
//! The work is cut into units, one per (volume, group); a group is one light direction and
//! density scale (one transmittance rebuild) and `g_per_group` phase asymmetries (one phase LUT
//! each) of `points_per_g` points. Each unit is one shard file, written atomically and named
//! after the unit, so a run can be resumed (finished units are skipped), split with
//! `shard = (k, n)` (unit i belongs to shard i % n) and merged by putting the files in one
//! directory: the manifest lists whatever finished units the directory holds. Every random
//! choice comes from the seed and the unit's indices, so a unit's content does not depend on
//! which shard or run made it (on a given adapter).

pub mod volumes;

use mrpnn_nn::DESCRIPTOR_WIDTH;
use mrpnn_render::{
    CollisionRay, DescriptorPass, FeatureInputs, GpuContext, GpuScene, LabelWalker, PointQuery,
    WalkQuery, WalkSettings, WalkStats,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use volumes::VolumeSpec;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum DatagenError {
    /// A GPU pass failed.
    #[error(transparent)]
    Render(#[from] mrpnn_render::RenderError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A setting or an existing file is inconsistent; the message says which.
    #[error("{0}")]
    Invalid(String),
}

/// The sampling ranges (documented in the model card; they cover the viewer's sliders).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ranges {
    /// Density scale, drawn log-uniformly.
    pub density_scale: [f32; 2],
    /// g, drawn uniformly from [0, max] with probability `g_positive`, else from [min, 0].
    pub g: [f32; 2],
    /// Probability of a non-negative g.
    pub g_positive: f32,
    /// If positive, each drawn g is rounded to a multiple of this step (then clamped into
    /// `g`), so a run meets the same few g values again and again and builds each one's phase
    /// LUT once (seconds on lavapipe), reusing it for every volume and group after that; this
    /// is what makes many light groups and g values per volume affordable. 0: g is continuous
    /// (data sets v1-v11). Left out of the fingerprint when 0, so those data sets' manifests
    /// stay valid.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub g_step: f32,
    /// Half-width, in unit-cube units, of the central box `[-w, w]^3` that the point-sampling
    /// rays aim at. [`CENTRAL_TARGET`] (data sets v1-v21) seldom sends a ray past the
    /// volume's rim; 0.5 aims them over the whole cube, nearer to how a camera's rays cover a
    /// cloud's silhouette (model card, "The front-lit error is in the sampling of points").
    /// Left out of the fingerprint at [`CENTRAL_TARGET`], so earlier manifests stay valid.
    #[serde(default = "central_target", skip_serializing_if = "is_central_target")]
    pub target_half_width: f32,
    /// If true, each point-sampling ray's eye is drawn so that its angle to the group's sun is
    /// uniform in [0, 180] degrees (azimuth uniform): front- and back-lit views, narrow cones
    /// that eyes uniform on the sphere (false: data sets v1-v22) seldom draw, come about twice
    /// as often. Left out of the fingerprint when false, so earlier manifests stay valid.
    #[serde(default, skip_serializing_if = "is_false")]
    pub uniform_eye_sun_angle: bool,
    /// Collisions kept per point-sampling ray, at most: the first, then those of a walk that
    /// scatters on from it by HG([`PATH_VERTEX_G`]), as the authors' generator (`dataGen.cu`)
    /// samples points: a later vertex is kept when it lies at least [`PATH_VERTEX_SPACING`]
    /// from the one before, else one time in ten, and it is seen along the camera ray three
    /// times in four, else along the walk. This puts points inside the medium, not only on
    /// the skin a camera's rays first meet. 1 (data sets v1-v26): first collisions only. Left
    /// out of the fingerprint at 1, so earlier manifests stay valid.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub path_vertices: u32,
}

/// The asymmetry of the walk that carries a point-sampling ray on from its first collision
/// ([`Ranges::path_vertices`]): the authors' fixed g, forward, so the walk goes deeper.
pub const PATH_VERTEX_G: f32 = 0.857;

/// The distance (unit-cube units) a later vertex of a point-sampling walk must lie from the
/// one before to be kept always (closer ones: one time in ten): the authors' 1/8.
pub const PATH_VERTEX_SPACING: f32 = 0.125;

/// The most collisions per point-sampling ray that [`Ranges::path_vertices`] may ask for.
pub const MAX_PATH_VERTICES: u32 = 8;

fn one() -> u32 {
    1
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

/// The ray targets' half-width of data sets v1-v21 (unit-cube units).
pub const CENTRAL_TARGET: f32 = 0.35;

fn central_target() -> f32 {
    CENTRAL_TARGET
}

fn is_central_target(v: &f32) -> bool {
    *v == CENTRAL_TARGET
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn is_false(v: &bool) -> bool {
    !*v
}

impl Ranges {
    /// Sets g to be drawn uniformly over [lo, hi] (lo <= 0 <= hi): `g_positive` is then the
    /// share of the range at or above 0. Setting `g` alone keeps the old `g_positive`, so a
    /// range starting at 0 would put that share of the draws at exactly 0.
    pub fn set_uniform_g(&mut self, lo: f32, hi: f32) {
        self.g = [lo, hi];
        self.g_positive = if hi > lo { hi / (hi - lo) } else { 1.0 };
    }
}

impl Default for Ranges {
    fn default() -> Ranges {
        Ranges {
            density_scale: [0.5, 512.0],
            g: [-0.95, 0.95],
            g_positive: 0.8,
            g_step: 0.0,
            target_half_width: CENTRAL_TARGET,
            uniform_eye_sun_angle: false,
            path_vertices: 1,
        }
    }
}

/// A data set's settings: everything that determines its content.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetConfig {
    /// Voxels per axis of every procedural volume.
    pub resolution: usize,
    /// (light, density scale) groups per volume.
    pub groups_per_volume: u32,
    /// g values per group.
    pub g_per_group: u32,
    /// Points per g value.
    pub points_per_g: u32,
    /// Random walks per label.
    pub walks: u32,
    /// Collision orders per walk (the bounce cap).
    pub max_orders: u32,
    /// Master seed.
    pub seed: u64,
    /// Parameter ranges.
    pub ranges: Ranges,
    /// The volumes sampled, by name.
    pub volumes: Vec<String>,
}

impl Default for DatasetConfig {
    fn default() -> DatasetConfig {
        DatasetConfig {
            resolution: 128,
            groups_per_volume: 16,
            g_per_group: 4,
            points_per_g: 64,
            walks: 1024,
            max_orders: 512,
            seed: 1,
            ranges: Ranges::default(),
            volumes: volumes::sampled()
                .iter()
                .map(|v| v.name.to_string())
                .collect(),
        }
    }
}

impl DatasetConfig {
    /// Checks ranges and names; the message names the bad setting.
    pub fn validate(&self) -> Result<Vec<&'static VolumeSpec>, DatagenError> {
        let bad = |m: String| Err(DatagenError::Invalid(m));
        if !(8..=512).contains(&self.resolution) {
            return bad(format!(
                "resolution {}: must be in 8..=512",
                self.resolution
            ));
        }
        for (name, v) in [
            ("groups per volume", self.groups_per_volume),
            ("g per group", self.g_per_group),
            ("points per g", self.points_per_g),
            ("walks", self.walks),
            ("max orders", self.max_orders),
        ] {
            if v == 0 {
                return bad(format!("{name} is 0: must be >= 1"));
            }
        }
        if self.max_orders > 4096 || self.walks > 1 << 20 {
            return bad(format!(
                "{} walks x {} orders: at most 2^20 walks and 4096 orders",
                self.walks, self.max_orders
            ));
        }
        let r = self.ranges;
        let density_ok = r.density_scale[0] > 0.0
            && r.density_scale[1] >= r.density_scale[0]
            && r.density_scale[1].is_finite();
        let g_ok = r.g[0] > -1.0 && r.g[0] <= 0.0 && r.g[1] >= 0.0 && r.g[1] < 1.0;
        if !density_ok || !g_ok || !(0.0..=1.0).contains(&r.g_positive) {
            return bad(format!(
                "ranges {r:?}: need 0 < density min <= max < inf, -1 < g min <= 0 <= g max < 1, g_positive in [0, 1]"
            ));
        }
        if !(0.0..=0.5).contains(&r.g_step) {
            return bad(format!(
                "g step {}: must be 0 (continuous) or in (0, 0.5]",
                r.g_step
            ));
        }
        if !(r.target_half_width > 0.0 && r.target_half_width <= 0.5) {
            return bad(format!(
                "ray target half-width {}: must be in (0, 0.5] (the unit cube's half-width)",
                r.target_half_width
            ));
        }
        if !(1..=MAX_PATH_VERTICES).contains(&r.path_vertices) {
            return bad(format!(
                "path vertices {}: must be in [1, {MAX_PATH_VERTICES}]",
                r.path_vertices
            ));
        }
        self.volumes
            .iter()
            .map(|n| {
                volumes::by_name(n).ok_or_else(|| {
                    DatagenError::Invalid(format!("unknown volume {n:?} (see volumes::ALL)"))
                })
            })
            .collect()
    }

    /// Total units (shard files) of the data set.
    pub fn unit_count(&self) -> u32 {
        self.volumes.len() as u32 * self.groups_per_volume
    }
}

/// One unit of work: a volume and a group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unit {
    /// Index into the config's volumes.
    pub volume: u32,
    /// Group within the volume.
    pub group: u32,
}

impl Unit {
    /// The shard file name.
    pub fn file_name(&self, config: &DatasetConfig) -> String {
        format!(
            "{}-g{:04}.safetensors",
            config.volumes[self.volume as usize], self.group
        )
    }
}

/// The units of shard `k` of `n`, in order.
pub fn units(config: &DatasetConfig, shard: (u32, u32)) -> Vec<Unit> {
    (0..config.unit_count())
        .filter(|i| i % shard.1 == shard.0)
        .map(|i| Unit {
            volume: i / config.groups_per_volume,
            group: i % config.groups_per_volume,
        })
        .collect()
}

/// SplitMix64, seeded per unit so units are independent of scheduling.
struct Rng(u64);

impl Rng {
    fn new(seed: u64, a: u64, b: u64, c: u64) -> Rng {
        let mut r = Rng(seed ^ 0x6A09_E667_F3BC_C908);
        for v in [a, b, c] {
            r.0 ^= v.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            r.next();
        }
        r
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn unit_vector(&mut self) -> [f32; 3] {
        let z = 1.0 - 2.0 * self.uniform();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * self.uniform();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

fn normalize(v: [f32; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / l)
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The group's light and density scale.
pub fn group_parameters(config: &DatasetConfig, unit: Unit) -> ([f32; 3], f32) {
    let mut rng = Rng::new(config.seed, unit.volume as u64, unit.group as u64, 0);
    let light = rng.unit_vector();
    let [lo, hi] = config.ranges.density_scale;
    let density = lo * (hi / lo).powf(rng.uniform());
    (light, density)
}

fn draw_g(rng: &mut Rng, r: &Ranges) -> f32 {
    let g = if rng.uniform() < r.g_positive {
        r.g[1] * rng.uniform()
    } else {
        r.g[0] * rng.uniform()
    };
    if r.g_step > 0.0 {
        ((g / r.g_step).round() * r.g_step).clamp(r.g[0], r.g[1])
    } else {
        g
    }
}

/// A random unit vector orthogonal to `w`: the stencil roll.
fn roll(rng: &mut Rng, w: [f32; 3]) -> [f32; 3] {
    loop {
        let c = cross(w, rng.unit_vector());
        let l2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        if l2 > 1e-4 {
            return normalize(c);
        }
    }
}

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
    pub camera: mrpnn_render::camera::Camera,
    /// Side of the (square) image, pixels.
    pub size: u32,
}

/// A viewpoint's direction from the volume's centre: uniform on the sphere, or (with the
/// ranges' `uniform_eye_sun_angle`) at an angle to `light` drawn uniformly in [0, pi].
fn draw_eye_direction(rng: &mut Rng, ranges: &Ranges, light: [f32; 3]) -> [f32; 3] {
    if !ranges.uniform_eye_sun_angle {
        return rng.unit_vector();
    }
    let theta = std::f32::consts::PI * rng.uniform();
    let across = roll(rng, light);
    let (s, c) = theta.sin_cos();
    normalize([0, 1, 2].map(|a| c * light[a] + s * across[a]))
}

/// One point-sampling ray: an eye 1.6 from the centre (see [`draw_eye_direction`]) and the
/// point it aims at, uniform in the box `[-w, w]^3` (w: the ranges' `target_half_width`).
fn draw_ray(rng: &mut Rng, ranges: &Ranges, light: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let eye = draw_eye_direction(rng, ranges, light).map(|v| 1.6 * v);
    let w = ranges.target_half_width;
    (eye, [0, 1, 2].map(|_| 2.0 * w * rng.uniform() - w))
}

/// A direction drawn from the normalized Henyey-Greenstein lobe about `w` (asymmetry `g`).
fn sample_hg_direction(rng: &mut Rng, w: [f32; 3], g: f32) -> [f32; 3] {
    let u = rng.uniform();
    let cos_t = if g.abs() > 1e-3 {
        let q = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        ((1.0 + g * g - q * q) / (2.0 * g)).clamp(-1.0, 1.0)
    } else {
        1.0 - 2.0 * u
    };
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let across = roll(rng, w);
    normalize([0, 1, 2].map(|a| cos_t * w[a] + sin_t * across[a]))
}

/// One point of a sampling walk: where it is, and the direction it is seen along.
#[derive(Clone, Copy)]
struct WalkVertex {
    position: [f32; 3],
    view: [f32; 3],
}

/// `config.points_per_g` points drawn at the first collisions of the rays of [`draw_ray`]
/// (and, with the ranges' `path_vertices` above 1, at later vertices of a walk from each),
/// each with a random stencil roll; also how many of them lie at a later vertex.
fn sample_points(
    ctx: &GpuContext,
    walker: &LabelWalker,
    scene: &GpuScene,
    inputs: &FeatureInputs,
    config: &DatasetConfig,
    rng: &mut Rng,
    seed: u32,
) -> Result<(Vec<PointQuery>, usize), DatagenError> {
    let count = config.points_per_g as usize;
    let density_scale = inputs.density_scale;
    let mut points = Vec::with_capacity(count);
    let mut later = 0;
    let mut collide = |rays: &[CollisionRay]| -> Result<Vec<Option<f32>>, DatagenError> {
        Ok(walker.first_collisions(ctx, scene, density_scale, rays, seed)?)
    };
    // Thin media let most rays through: try up to 32 rounds of 4x the points still needed.
    for round in 0..32u32 {
        let need = count - points.len();
        if need == 0 {
            break;
        }
        let rays: Vec<CollisionRay> = (0..need * 4)
            .map(|i| {
                let (eye, target) = draw_ray(rng, &config.ranges, inputs.light);
                CollisionRay {
                    origin: eye,
                    id: round * 1_000_003 + i as u32,
                    direction: normalize([0, 1, 2].map(|a| target[a] - eye[a])),
                    _pad: 0,
                }
            })
            .collect();
        let hits = collide(&rays)?;
        let walks = walk_on(&config.ranges, rng, &rays, &hits, &mut collide)?;
        for walk in walks {
            for (vertex, v) in walk.into_iter().enumerate() {
                if points.len() == count {
                    break;
                }
                points.push(PointQuery::new(v.position, v.view, roll(rng, v.view)));
                later += usize::from(vertex > 0);
            }
        }
    }
    Ok((points, later))
}

/// The kept vertices of each ray's sampling walk, in ray order: its first collision (none if
/// it missed the medium), then up to `path_vertices - 1` more ([`Ranges::path_vertices`]);
/// `collide` tracks rays to their first collisions (`hits` are those of `rays`).
fn walk_on(
    ranges: &Ranges,
    rng: &mut Rng,
    rays: &[CollisionRay],
    hits: &[Option<f32>],
    mut collide: impl FnMut(&[CollisionRay]) -> Result<Vec<Option<f32>>, DatagenError>,
) -> Result<Vec<Vec<WalkVertex>>, DatagenError> {
    let at = |o: [f32; 3], d: [f32; 3], t: f32| [0, 1, 2].map(|a| o[a] + t * d[a]);
    let mut walks: Vec<Vec<WalkVertex>> = rays
        .iter()
        .zip(hits)
        .map(|(ray, t)| {
            t.map(|t| WalkVertex {
                position: at(ray.origin, ray.direction, t),
                view: ray.direction,
            })
            .into_iter()
            .collect()
        })
        .collect();
    // (ray index, where the walk is, the direction it arrived along) of the walks still inside.
    let mut live: Vec<(usize, [f32; 3], [f32; 3])> = walks
        .iter()
        .enumerate()
        .filter_map(|(i, w)| w.first().map(|v| (i, v.position, v.view)))
        .collect();
    for vertex in 1..ranges.path_vertices {
        if live.is_empty() {
            break;
        }
        let onward: Vec<CollisionRay> = live
            .iter()
            .map(|&(i, position, arrived)| CollisionRay {
                origin: position,
                // A random stream of its own: vertex k's ids are the ray's plus k * 2^28,
                // apart from every first collision's while a round's ids stay below 2^28.
                id: rays[i].id.wrapping_add(vertex << 28),
                direction: sample_hg_direction(rng, arrived, PATH_VERTEX_G),
                _pad: 0,
            })
            .collect();
        let next = collide(&onward)?;
        let mut still = Vec::with_capacity(live.len());
        for ((&(i, from, _), ray), t) in live.iter().zip(&onward).zip(next) {
            let Some(t) = t else { continue };
            let position = at(from, ray.direction, t);
            let spaced = t >= PATH_VERTEX_SPACING || rng.uniform() < 0.1;
            let view = if rng.uniform() < 0.75 {
                rays[i].direction
            } else {
                ray.direction
            };
            if spaced {
                walks[i].push(WalkVertex { position, view });
            }
            still.push((i, position, ray.direction));
        }
        live = still;
    }
    Ok(walks)
}

/// Descriptors, queries and labels of labelled points, in the shard's layout.
#[derive(Default)]
struct Labelled {
    descriptors: Vec<f32>,
    queries: Vec<f32>,
    labels: Vec<mrpnn_render::PointLabel>,
}

impl Labelled {
    /// The shard file's bytes, with `meta` as its metadata.
    fn into_shard(self, meta: HashMap<String, String>) -> Vec<u8> {
        let n = self.labels.len();
        let k = self
            .labels
            .iter()
            .map(|l| l.orders.len())
            .max()
            .unwrap_or(0)
            .max(1);
        let mut orders = vec![0f32; n * k];
        for (i, l) in self.labels.iter().enumerate() {
            orders[i * k..i * k + l.orders.len()].copy_from_slice(&l.orders);
        }
        let mean: Vec<f32> = self.labels.iter().map(|l| l.mean).collect();
        let err: Vec<f32> = self.labels.iter().map(|l| l.std_error).collect();
        write_tensors(
            &[
                ("descriptor", vec![n, DESCRIPTOR_WIDTH], &self.descriptors),
                ("orders", vec![n, k], &orders),
                ("label_mean", vec![n], &mean),
                ("label_std_error", vec![n], &err),
                ("query", vec![n, 7], &self.queries),
            ],
            meta,
        )
    }
}

/// The passes that turn points into descriptors and labels.
struct Labeller<'a> {
    walker: &'a LabelWalker,
    descriptors: &'a DescriptorPass,
    batch: usize,
}

impl Labeller<'_> {
    /// Gathers the descriptors of `points` and labels them by random walks (query ids from
    /// `id_base`), appending both to `out`; `progress(points_done)` after each label batch.
    #[allow(clippy::too_many_arguments)]
    fn label(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        (inputs, walk): (&FeatureInputs, &WalkSettings),
        points: &[PointQuery],
        id_base: u32,
        out: &mut Labelled,
        report: &mut UnitReport,
        progress: &mut impl FnMut(usize),
    ) -> Result<(), DatagenError> {
        let results = self.descriptors.gather(ctx, scene, inputs, points)?;
        let walk_queries: Vec<WalkQuery> = points
            .iter()
            .enumerate()
            .map(|(i, p)| WalkQuery {
                u: p.u,
                g: inputs.g,
                omega: p.omega,
                id: id_base.wrapping_add(i as u32),
            })
            .collect();
        for chunk in walk_queries.chunks(self.batch.max(1)) {
            let (l, s) = self.walker.walk(ctx, scene, walk, chunk)?;
            out.labels.extend(l);
            report.stats += s;
            report.points += chunk.len();
            progress(report.points);
        }
        for (d, q) in results.iter().zip(&walk_queries) {
            out.descriptors.extend_from_slice(&d.density);
            out.descriptors.extend_from_slice(&d.transmittance);
            out.descriptors.extend_from_slice(&d.phase);
            out.descriptors.push(d.g);
            out.descriptors.push(d.gamma);
            out.queries.extend_from_slice(&q.u);
            out.queries.extend_from_slice(&q.omega);
            out.queries.push(q.g);
        }
        Ok(())
    }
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

/// What one unit produced.
#[derive(Clone, Debug, Default)]
pub struct UnitReport {
    /// Points labelled.
    pub points: usize,
    /// Of those, how many lie at a later vertex of their sampling walk
    /// ([`Ranges::path_vertices`]), not at a first collision.
    pub later_vertices: usize,
    /// Walk counters.
    pub stats: WalkStats,
    /// Wall time, seconds.
    pub seconds: f64,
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
        scene.update(ctx, &inputs)?;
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
            scene.update(ctx, &inputs)?;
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

/// The config as canonical JSON: units made with different settings never mix.
pub fn config_fingerprint(config: &DatasetConfig) -> String {
    serde_json::to_string(config).expect("serialises")
}

fn write_tensors(tensors: &[(&str, Vec<usize>, &[f32])], meta: HashMap<String, String>) -> Vec<u8> {
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(name, shape, data)| {
            (
                name.to_string(),
                safetensors::tensor::TensorView::new(
                    safetensors::Dtype::F32,
                    shape.clone(),
                    bytemuck::cast_slice(data),
                )
                .expect("shape matches data"),
            )
        })
        .collect();
    safetensors::serialize(views, Some(meta)).expect("serialises")
}

/// One finished shard as the manifest lists it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShardEntry {
    /// File name, relative to the manifest.
    pub file: String,
    /// Volume name.
    pub volume: String,
    /// train or validation.
    pub split: String,
    /// Points in the shard.
    pub points: usize,
    /// Light direction of the group.
    pub light: String,
    /// Density scale of the group.
    pub density_scale: f32,
}

/// The data set's index: its settings and every finished shard in the directory.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Format version.
    pub version: u32,
    /// The settings all shards were made with.
    pub config: DatasetConfig,
    /// Total points.
    pub points: usize,
    /// The shards, sorted by file name.
    pub shards: Vec<ShardEntry>,
}

/// Reads a shard's metadata and point count; `None` if the file is not a complete shard.
pub fn read_shard_entry(path: &Path) -> Option<(ShardEntry, String)> {
    let bytes = std::fs::read(path).ok()?;
    let st = safetensors::SafeTensors::deserialize(&bytes).ok()?;
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).ok()?;
    let meta = meta.metadata().clone()?;
    let points = st.tensor("label_mean").ok()?.shape()[0];
    let entry = ShardEntry {
        file: path.file_name()?.to_string_lossy().into_owned(),
        volume: meta.get("volume")?.clone(),
        split: meta.get("split")?.clone(),
        points,
        light: meta.get("light")?.clone(),
        density_scale: meta.get("density_scale")?.parse().ok()?,
    };
    Some((entry, meta.get("config")?.clone()))
}

/// Scans `dir` for finished shards of `config` and writes `manifest.json`; refuses shards made
/// with other settings.
pub fn write_manifest(dir: &Path, config: &DatasetConfig) -> Result<Manifest, DatagenError> {
    let io = |source| DatagenError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let want = config_fingerprint(config);
    let mut shards = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let path = e.map_err(io)?.path();
        if path.extension().and_then(|s| s.to_str()) != Some("safetensors") {
            continue;
        }
        match read_shard_entry(&path) {
            Some((entry, fp)) if fp == want => shards.push(entry),
            Some(_) => {
                return Err(DatagenError::Invalid(format!(
                    "{} was made with other settings than this run's; use another output \
                     directory or the same settings",
                    path.display()
                )));
            }
            None => {}
        }
    }
    shards.sort_by(|a, b| a.file.cmp(&b.file));
    let manifest = Manifest {
        version: 1,
        config: config.clone(),
        points: shards.iter().map(|s| s.points).sum(),
        shards,
    };
    let path = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).expect("serialises");
    std::fs::write(&path, text).map_err(|source| DatagenError::Io { path, source })?;
    Ok(manifest)
}

/// Whether `dir/unit` already holds a finished shard of `config` (resuming skips it).
pub fn unit_done(dir: &Path, config: &DatasetConfig, unit: Unit) -> Result<bool, DatagenError> {
    let path = dir.join(unit.file_name(config));
    if !path.exists() {
        return Ok(false);
    }
    match read_shard_entry(&path) {
        Some((_, fp)) if fp == config_fingerprint(config) => Ok(true),
        Some(_) => Err(DatagenError::Invalid(format!(
            "{} was made with other settings than this run's; use another output directory or \
             the same settings",
            path.display()
        ))),
        // An unreadable file is not ours to delete: say so.
        None => Err(DatagenError::Invalid(format!(
            "{} exists but is not a complete shard; remove it to regenerate that unit",
            path.display()
        ))),
    }
}

/// Writes a shard atomically (temporary file, then rename).
pub fn write_shard(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), DatagenError> {
    let tmp = dir.join(format!(".{name}.partial"));
    let path = dir.join(name);
    std::fs::write(&tmp, bytes).map_err(|source| DatagenError::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, &path).map_err(|source| DatagenError::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fraction of 100,000 drawn eyes within `degrees` of the sun.
    fn fraction_within(ranges: &Ranges, light: [f32; 3], degrees: f32) -> f64 {
        let mut rng = Rng::new(5, 0, 0, 0);
        let cos_max = degrees.to_radians().cos();
        let n = 100_000;
        let near = (0..n)
            .filter(|_| {
                let e = draw_eye_direction(&mut rng, ranges, light);
                let len = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
                assert!((len - 1.0).abs() < 1e-5, "eye direction {e:?} is not unit");
                e[0] * light[0] + e[1] * light[1] + e[2] * light[2] >= cos_max
            })
            .count();
        near as f64 / n as f64
    }

    /// Within 30 degrees of the sun: (1 - cos 30) / 2 = 6.70% of eyes on the sphere, 30/180 =
    /// 16.67% with the uniform angle. Binomial standard errors at n = 1e5 are under 0.12%, so
    /// 0.5% tolerances cannot fail by chance and separate the two by 20 of them.
    #[test]
    fn uniform_eye_sun_angle_draws_front_lit_eyes_as_often_as_its_angle_says() {
        let light = normalize([0.3, -0.4, 0.8]);
        let mut ranges = Ranges::default();
        let sphere = fraction_within(&ranges, light, 30.0);
        assert!((sphere - 0.0670).abs() < 0.005, "sphere: {sphere}");
        ranges.uniform_eye_sun_angle = true;
        for (degrees, expected) in [(30.0, 30.0 / 180.0), (90.0, 0.5), (150.0, 150.0 / 180.0)] {
            let got = fraction_within(&ranges, light, degrees);
            assert!(
                (got - expected).abs() < 0.005,
                "{degrees} deg: {got}, want {expected}"
            );
        }
    }
}
