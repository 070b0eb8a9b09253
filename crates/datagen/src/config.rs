//! What determines a data set's content: the sampling ranges ([`Ranges`]), the settings
//! ([`DatasetConfig`]) and the units of work they cut into ([`Unit`], [`units`]).

use crate::DatagenError;
use crate::volumes::{self, VolumeSpec};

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
    /// cloud's silhouette (training/EXPERIMENTS.md, "The front-lit error is in the sampling of points").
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
