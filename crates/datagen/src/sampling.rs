//! Where a data set's points come from: random numbers seeded per unit ([`Rng`]), a group's
//! light and density and each g ([`group_parameters`]), and the points at the collisions of
//! point-sampling rays and the walks that carry them on ([`sample_points`]).

use crate::DatagenError;
use crate::config::{DatasetConfig, PATH_VERTEX_G, PATH_VERTEX_SPACING, Ranges, Unit};
use mrpnn_render::{CollisionRay, FeatureInputs, GpuContext, GpuScene, LabelWalker, PointQuery};

/// SplitMix64, seeded per unit so units are independent of scheduling.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn new(seed: u64, a: u64, b: u64, c: u64) -> Rng {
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
    pub(crate) fn uniform(&mut self) -> f32 {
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

pub(crate) fn draw_g(rng: &mut Rng, r: &Ranges) -> f32 {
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
pub(crate) fn roll(rng: &mut Rng, w: [f32; 3]) -> [f32; 3] {
    loop {
        let c = cross(w, rng.unit_vector());
        let l2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        if l2 > 1e-4 {
            return normalize(c);
        }
    }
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
pub(crate) fn sample_points(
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
