//! Training labels (algorithm.md section 7) against independent estimates.
//!
//! 1. Finite differencing two path-traced renders: with albedo 1, sky 0 and I = 1, a pixel of
//!    the full path tracer minus the same pixel with the bounce cap at 1 (single scattering)
//!    is E[S_ms(u, omega)] over the camera ray's first collisions u. The label pass estimates
//!    the same per pixel from first collisions of the same (unjittered) rays and walks from
//!    each. Both are unbiased Monte Carlo with their own error bars (Welford variances of
//!    the two renders; the sample variance of the per-collision labels), so each pixel's
//!    difference divided by the combined standard error is ~N(0, 1): we require |z| < 5 on
//!    every pixel (64 pixels: a false alarm has probability < 1e-4) and mean z^2 in
//!    [0.5, 1.6] (the mean of 64 chi^2_1 draws has standard deviation 0.18, so this is a
//!    >3-sigma band; it also fails if the error bars were grossly overestimated).
//! 2. Per-order reconstruction: labels reconstructed at albedo 0.8 and 0.95 from albedo-1
//!    walks (sum a^k c_k) equal labels walked directly at that albedo, within 5 combined
//!    standard errors per point. The albedo-1 error bar is used for the reconstruction: it
//!    bounds the error at a < 1 (every order's weight shrinks), so this test is conservative.
//! 3. An independent walker: the same walks written in plain Rust on the CPU (global majorant,
//!    its own random numbers), from the same points, in a dense back-lit cloud. It shares no
//!    GPU code with the walker or the path tracer, so a fault common to both (like lavapipe's
//!    long-loop fault, which made the labels 11% dark where walks are long) cannot hide.

use glam::Vec3;
use mrpnn_render::{
    CollisionRay, GpuContext, GpuScene, LabelWalker, PathTracer, RenderSettings, Sampling,
    WalkQuery, WalkSettings, twin,
};
use mrpnn_scene::Scene;
use mrpnn_volume::{DenseGrid, Placement, procedural};

fn settings(size: u32, density: f32) -> RenderSettings {
    let mut scene = Scene::default_scene();
    scene.camera.width = size;
    scene.camera.height = size;
    scene.volume.density_scale = density;
    scene.medium.g = 0.6;
    scene.medium.albedo = [1.0; 3];
    scene.sky.radiance = [0.0; 3];
    scene.sun.intensity = [1.0; 3];
    scene.sun.direction = [0.6, 0.8, 0.0];
    scene.camera.fov_y_degrees = 20.0;
    scene.camera.look_at = [0.0, 0.05, 0.0];
    scene.validate().unwrap();
    RenderSettings::from_scene(&scene)
}

#[test]
fn labels_match_finite_differenced_path_traced_renders() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "labels_match_finite_differenced_path_traced_renders",
        GpuContext::new(),
    ) else {
        return;
    };
    let s = settings(8, 24.0);
    labels_match_renders(&ctx, &procedural::cumulus(32, 5), &s, 4096);
}

/// The same in a dense medium, where walks are long: the default cloud (128^3) at density
/// scale 128, the quality table's. With 32 walks per invocation this measured the labels 11%
/// low on lavapipe (mean z^2 4.6); with one walk per invocation, mean z^2 1.14.
#[test]
fn labels_match_path_traced_renders_in_dense_media() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "labels_match_path_traced_renders_in_dense_media",
        GpuContext::new(),
    ) else {
        return;
    };
    let s = settings(8, 128.0);
    labels_match_renders(&ctx, &procedural::default_cloud(), &s, 1024);
}

/// Test 1 of the module docs on `grid` seen with `s` (an 8 x 8 image), `spp` paths per pixel.
fn labels_match_renders(
    ctx: &GpuContext,
    grid: &mrpnn_volume::DenseGrid,
    s: &RenderSettings,
    spp: u32,
) {
    let size = s.width;
    let mut volume = GpuScene::new(ctx, grid).unwrap();
    let tracer = PathTracer::new(ctx).unwrap();
    let sampling = |seed| Sampling {
        spp,
        seed,
        jitter: false,
    };
    let full = tracer
        .render(ctx, &mut volume, s, sampling(1), |_, _| {})
        .unwrap();
    let mut single_settings = s.clone();
    single_settings.max_bounces = 1;
    let single = tracer
        .render(ctx, &mut volume, &single_settings, sampling(2), |_, _| {})
        .unwrap();
    // Truncation must not matter: in the dense case 22 of 65,536 paths reach 1024 vertices.
    assert!(
        full.stats.bounce_capped * 1000 <= full.stats.paths,
        "full render hit the bounce cap {} times",
        full.stats.bounce_capped
    );

    let walker = LabelWalker::new(ctx).unwrap();
    let per_pixel = 48usize;
    let mut rays = Vec::new();
    for py in 0..size {
        for px in 0..size {
            let d = s.camera.ray(size, size, px as f32 + 0.5, py as f32 + 0.5);
            for _ in 0..per_pixel {
                rays.push(CollisionRay {
                    origin: s.camera.origin,
                    id: rays.len() as u32 + 7,
                    direction: d,
                    _pad: 0,
                });
            }
        }
    }
    let queries = first_collision_queries(ctx, &walker, &volume, s.density_scale, s.g, &rays, 3);
    let walk = WalkSettings {
        sun_direction: s.sun_direction,
        density_scale: s.density_scale,
        walks: 64,
        max_orders: 1024,
        walk_albedo: 1.0,
        seed: 4,
    };
    let mut labels = Vec::new();
    for chunk in queries.chunks(256) {
        let (l, stats) = walker.walk(ctx, &volume, &walk, chunk).unwrap();
        assert!(stats.bounce_capped * 1000 <= stats.walks, "{stats:?}");
        assert_eq!(stats.step_capped, 0);
        labels.extend(l);
    }
    let mut label_of = labels.iter().zip(&queries).map(|(l, q)| (q.id, l.mean));
    let mut next = label_of.next();
    let mut z2 = Vec::new();
    for (pixel, chunk) in rays.chunks(per_pixel).enumerate() {
        // Per-ray values: the label where the ray collided, 0 where it escaped.
        let values: Vec<f64> = chunk
            .iter()
            .map(|r| match next {
                Some((id, v)) if id == r.id => {
                    next = label_of.next();
                    v as f64
                }
                _ => 0.0,
            })
            .collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let (px, py) = (pixel as u32 % size, pixel as u32 / size);
        let diff = full.image.get(px, py)[1] as f64 - single.image.get(px, py)[1] as f64;
        let err2 = full.variance_of_mean.get(px, py)[1] as f64
            + single.variance_of_mean.get(px, py)[1] as f64
            + var / n;
        if err2 == 0.0 {
            assert!(
                mean == 0.0 && diff.abs() < 1e-6,
                "pixel {pixel}: {mean} vs {diff}"
            );
            continue;
        }
        let z = (mean - diff) / err2.sqrt();
        assert!(
            z.abs() < 5.0,
            "pixel {pixel}: labels {mean:.4} vs path-traced difference {diff:.4} (z = {z:.2})"
        );
        z2.push(z * z);
    }
    let mean_z2 = z2.iter().sum::<f64>() / z2.len() as f64;
    eprintln!(
        "labels vs finite-differenced renders: {} pixels, mean z^2 = {mean_z2:.3}",
        z2.len()
    );
    assert!(z2.len() >= 32, "too few lit pixels: {}", z2.len());
    assert!((0.5..=1.6).contains(&mean_z2), "mean z^2 = {mean_z2}");
}

/// Walk queries at phase g from the first collisions of `rays` (delta tracking, `seed`); rays
/// that leave the medium give none.
fn first_collision_queries(
    ctx: &GpuContext,
    walker: &LabelWalker,
    volume: &GpuScene,
    density_scale: f32,
    g: f32,
    rays: &[CollisionRay],
    seed: u32,
) -> Vec<WalkQuery> {
    let hits = walker
        .first_collisions(ctx, volume, density_scale, rays, seed)
        .unwrap();
    rays.iter()
        .zip(&hits)
        .filter_map(|(r, t)| {
            t.map(|t| WalkQuery {
                u: [0, 1, 2].map(|a| r.origin[a] + t * r.direction[a]),
                g,
                omega: r.direction,
                id: r.id,
            })
        })
        .collect()
}

#[test]
fn per_order_sums_reconstruct_labels_walked_at_lower_albedo() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "per_order_sums_reconstruct_labels_walked_at_lower_albedo",
        GpuContext::new(),
    ) else {
        return;
    };
    let grid = procedural::cumulus(32, 6);
    let volume = GpuScene::new(&ctx, &grid).unwrap();
    let walker = LabelWalker::new(&ctx).unwrap();
    let density_scale = 64.0;
    // Points inside the cloud: first collisions of rays toward the centre.
    let rays: Vec<CollisionRay> = (0..64)
        .map(|i| {
            let a = i as f32 * 0.7;
            let o = [1.2 * a.cos(), 0.3 * (i as f32 * 0.37).sin(), 1.2 * a.sin()];
            let d = [-o[0], -o[1], -o[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            CollisionRay {
                origin: o,
                id: i,
                direction: d.map(|v| v / l),
                _pad: 0,
            }
        })
        .collect();
    let mut queries =
        first_collision_queries(&ctx, &walker, &volume, density_scale, 0.857, &rays, 1);
    queries.truncate(16);
    assert!(queries.len() >= 12, "{} points", queries.len());
    let base = WalkSettings {
        sun_direction: [0.0, 0.6, 0.8],
        density_scale,
        walks: 4096,
        max_orders: 512,
        walk_albedo: 1.0,
        seed: 10,
    };
    let (per_order, _) = walker.walk(&ctx, &volume, &base, &queries).unwrap();
    for a in [0.8f32, 0.95] {
        let direct_settings = WalkSettings {
            walk_albedo: a,
            seed: 11,
            ..base
        };
        let (direct, _) = walker
            .walk(&ctx, &volume, &direct_settings, &queries)
            .unwrap();
        for (i, (p, d)) in per_order.iter().zip(&direct).enumerate() {
            let rec = p.s_ms(a) as f64;
            let err = ((p.std_error as f64).powi(2) + (d.std_error as f64).powi(2)).sqrt();
            let z = (rec - d.mean as f64) / err;
            assert!(
                z.abs() < 5.0,
                "albedo {a}, point {i}: reconstructed {rec:.5} vs direct {:.5} +- {:.5}",
                d.mean,
                d.std_error
            );
            assert!(
                rec < p.mean as f64,
                "a lower albedo must give a smaller label"
            );
        }
    }
}

/// Test 3 of the module docs: the default cloud at density 128, lit from behind (the quality
/// table's back light), g 0, albedo-1 walks from the first collisions of a 16 x 16 grid of the
/// camera's rays. The two totals over the ~200 points are independent unbiased estimates of
/// one number; their difference over the combined standard error (the walks' sample
/// variances) is ~N(0, 1), so |z| < 4 (false alarm < 1e-4). The combined error is ~2% of the
/// total, so an 11% bias (the lavapipe fault) reads z ~ 5. The CPU walker samples the density
/// with exact trilinear weights, the GPU with its texture filter; their difference is far
/// below that error. On lavapipe it reads ratio 1.046, z 2.06 (209 points; deterministic: both
/// walkers' random numbers are seeded).
#[test]
fn labels_match_an_independent_cpu_walker_in_back_light() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "labels_match_an_independent_cpu_walker_in_back_light",
        GpuContext::new(),
    ) else {
        return;
    };
    let size = 16;
    let mut s = settings(size, 128.0);
    s.sun_direction = Vec3::new(0.3, 0.3, -0.9).normalize().to_array();
    s.g = 0.0;
    let grid = procedural::default_cloud();
    let volume = GpuScene::new(&ctx, &grid).unwrap();
    let walker = LabelWalker::new(&ctx).unwrap();
    let rays: Vec<CollisionRay> = (0..size * size)
        .map(|i| CollisionRay {
            origin: s.camera.origin,
            id: i,
            direction: s
                .camera
                .ray(size, size, (i % size) as f32 + 0.5, (i / size) as f32 + 0.5),
            _pad: 0,
        })
        .collect();
    let queries = first_collision_queries(&ctx, &walker, &volume, s.density_scale, s.g, &rays, 3);
    assert!(queries.len() >= 150, "{} points", queries.len());
    let max_orders = 1024;
    let walk = WalkSettings {
        sun_direction: s.sun_direction,
        density_scale: s.density_scale,
        walks: 1024,
        max_orders,
        walk_albedo: 1.0,
        seed: 12,
    };
    let (mut gpu_total, mut gpu_var) = (0.0f64, 0.0f64);
    for chunk in queries.chunks(64) {
        for l in walker.walk(&ctx, &volume, &walk, chunk).unwrap().0 {
            gpu_total += l.mean as f64;
            gpu_var += (l.std_error as f64).powi(2);
        }
    }
    let medium = CpuMedium::new(&grid, s.density_scale);
    let sun = Vec3::from(s.sun_direction);
    let cpu_walks = 512;
    let mut rng = SplitMix(0x5eed);
    let (mut cpu_total, mut cpu_var) = (0.0f64, 0.0f64);
    for q in &queries {
        let (mut sum, mut sum_sq) = (0.0f64, 0.0f64);
        for _ in 0..cpu_walks {
            let v = medium.walk(q, sun, max_orders, &mut rng);
            sum += v;
            sum_sq += v * v;
        }
        let n = cpu_walks as f64;
        let mean = sum / n;
        cpu_total += mean;
        cpu_var += (sum_sq / n - mean * mean) / (n - 1.0);
    }
    let z = (gpu_total - cpu_total) / (gpu_var + cpu_var).sqrt();
    eprintln!(
        "labels vs CPU walker, {} points: ratio {:.4}, z = {z:.2} (combined error {:.2}%)",
        queries.len(),
        gpu_total / cpu_total,
        100.0 * (gpu_var + cpu_var).sqrt() / cpu_total
    );
    assert!(
        z.abs() < 4.0,
        "GPU labels {gpu_total:.4} vs CPU walker {cpu_total:.4}: z = {z:.2}"
    );
}

/// SplitMix64: the CPU walker's random numbers, uniform in [0, 1).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// The medium of `shaders/shared/medium.wgsl` on the CPU, with one global majorant instead of the
/// majorant grid (slower, and independent of it).
struct CpuMedium<'a> {
    grid: &'a DenseGrid,
    placement: Placement,
    dims: Vec3,
    density_scale: f32,
    majorant: f32,
}

impl<'a> CpuMedium<'a> {
    fn new(grid: &'a DenseGrid, density_scale: f32) -> Self {
        CpuMedium {
            grid,
            placement: grid.placement(),
            dims: Vec3::from(grid.dims().map(|v| v as f32)),
            density_scale,
            majorant: density_scale * grid.stats().max,
        }
    }

    fn sigma(&self, p: Vec3) -> f32 {
        let q = Vec3::from(self.placement.grid_point(p.to_array()));
        if q.min_element() < 0.0 || q.cmpgt(self.dims).any() {
            return 0.0;
        }
        self.density_scale * twin::trilinear_clamp(self.grid, q.to_array())
    }

    /// Start and end of the ray's overlap with the grid's box (start >= end: none), found in
    /// the grid's voxel space.
    fn span(&self, o: Vec3, d: Vec3) -> (f32, f32) {
        let q0 = Vec3::from(self.placement.grid_point(o.to_array()));
        let dq = Vec3::from(self.placement.grid_vector(d.to_array()));
        let a = -q0 / dq;
        let b = (self.dims - q0) / dq;
        (a.min(b).max_element().max(0.0), a.max(b).min_element())
    }

    /// Delta tracking: the distance to the next collision, None if the ray leaves.
    fn collision(&self, o: Vec3, d: Vec3, rng: &mut SplitMix) -> Option<f32> {
        let (mut t, end) = self.span(o, d);
        loop {
            t -= (1.0 - rng.next()).ln() / self.majorant;
            if t >= end {
                return None;
            }
            if rng.next() * self.majorant < self.sigma(o + t * d) {
                return Some(t);
            }
        }
    }

    /// Ratio tracking with Russian roulette below 0.1, as the shader's mode 1.
    fn transmittance(&self, o: Vec3, d: Vec3, rng: &mut SplitMix) -> f32 {
        let (mut t, end) = self.span(o, d);
        let mut tr = 1.0f32;
        loop {
            t -= (1.0 - rng.next()).ln() / self.majorant;
            if t >= end {
                return tr;
            }
            tr *= 1.0 - self.sigma(o + t * d) / self.majorant;
            if tr < 0.1 {
                if rng.next() >= 0.5 {
                    return 0.0;
                }
                tr *= 2.0;
            }
        }
    }

    /// One albedo-1 walk of `shaders/labels/label_walks.wgsl` from query `q`: its total.
    fn walk(&self, q: &WalkQuery, sun: Vec3, max_orders: u32, rng: &mut SplitMix) -> f64 {
        let mut x = Vec3::from(q.u);
        let mut d = sample_hg(Vec3::from(q.omega), q.g, rng);
        let mut total = 0.0f64;
        for _ in 0..max_orders {
            let Some(t) = self.collision(x, d, rng) else {
                break;
            };
            x += t * d;
            total += (twin::hg_pi(d.dot(sun), q.g) * self.transmittance(x, sun, rng)) as f64;
            d = sample_hg(d, q.g, rng);
        }
        total
    }
}

/// A direction from the normalized HG phase about `w` (any basis about `w` will do).
fn sample_hg(w: Vec3, g: f32, rng: &mut SplitMix) -> Vec3 {
    let (u1, u2) = (rng.next(), rng.next());
    let mut cos_t = 1.0 - 2.0 * u1;
    if g.abs() > 1e-3 {
        let q = (1.0 - g * g) / (1.0 - g + 2.0 * g * u1);
        cos_t = ((1.0 + g * g - q * q) / (2.0 * g)).clamp(-1.0, 1.0);
    }
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (a, b) = w.any_orthonormal_pair();
    (sin_t * phi.cos() * a + sin_t * phi.sin() * b + cos_t * w).normalize()
}
