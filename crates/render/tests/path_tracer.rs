//! The reference path tracer against closed forms and against itself (statistically).
//!
//! Tolerances: each pixel's mean is compared with its expectation in units of its estimated
//! standard error (z-scores). With a few hundred samples per pixel the means are close to
//! normal, so |z| < 5 fails by chance about once in 1.7 million pixels, and the mean of z^2 over
//! N pixels has a standard deviation near sqrt(2/N) (0.06-0.09 here), so [0.7, 1.4] is a band
//! of more than four of them.

use glam::Vec3;
use mrpnn_imaging::Image;
use mrpnn_render::settings::Camera;
use mrpnn_render::twin;
use mrpnn_render::{
    EnvMap, EnvironmentSampling, GpuContext, GpuScene, Majorant, MediumSource, PathTracer,
    ReferenceEstimate, RenderSettings, Sampling, Sky, SkySource,
};
use mrpnn_scene::Scene;
use mrpnn_volume::{DenseGrid, VoxelAxes, procedural};
use std::sync::Arc;

fn settings(f: impl FnOnce(&mut Scene)) -> RenderSettings {
    let mut scene = Scene::default_scene();
    scene.camera.width = 16;
    scene.camera.height = 16;
    f(&mut scene);
    scene.validate().unwrap();
    let mut s = RenderSettings::from_scene(&scene);
    let l = scene.sun.direction;
    let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    s.sun_direction = l.map(|c| c / n);
    s
}

fn render(
    ctx: &GpuContext,
    grid: &impl MediumSource,
    s: &RenderSettings,
    spp: u32,
    seed: u32,
    majorant: Majorant,
) -> ReferenceEstimate {
    render_with(
        ctx,
        grid,
        s,
        spp,
        seed,
        majorant,
        EnvironmentSampling::default(),
    )
}

fn render_with(
    ctx: &GpuContext,
    grid: &impl MediumSource,
    s: &RenderSettings,
    spp: u32,
    seed: u32,
    majorant: Majorant,
    environment: EnvironmentSampling,
) -> ReferenceEstimate {
    let mut volume = GpuScene::with_majorant(ctx, grid, majorant).unwrap();
    PathTracer::new(ctx)
        .unwrap()
        .with_environment_sampling(environment)
        .render(
            ctx,
            &mut volume,
            s,
            Sampling {
                spp,
                seed,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap()
}

/// The pixel footprint average of `f(ray direction)`, by `n x n` sub-samples.
fn footprint(
    cam: &Camera,
    w: u32,
    h: u32,
    x: u32,
    y: u32,
    n: u32,
    f: impl Fn([f32; 3]) -> [f64; 3],
) -> [f64; 3] {
    let mut acc = [0f64; 3];
    for j in 0..n {
        for i in 0..n {
            let d = cam.ray(
                w,
                h,
                x as f32 + (i as f32 + 0.5) / n as f32,
                y as f32 + (j as f32 + 0.5) / n as f32,
            );
            let v = f(d);
            for c in 0..3 {
                acc[c] += v[c];
            }
        }
    }
    acc.map(|v| v / (n * n) as f64)
}

/// Chord length of the ray o + t d through the box [lo, hi].
fn chord(o: [f32; 3], d: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> f64 {
    let (mut t0, mut t1) = (0f64, f64::INFINITY);
    for a in 0..3 {
        let inv = 1.0 / d[a] as f64;
        let (mut ta, mut tb) = ((lo[a] - o[a]) as f64 * inv, (hi[a] - o[a]) as f64 * inv);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
    }
    (t1 - t0).max(0.0)
}

/// Asserts every pixel channel within 5 standard errors of `expected` (pixels whose samples
/// were all equal: see below), and returns the mean z^2.
fn check_z(est: &ReferenceEstimate, expected: &dyn Fn(u32, u32) -> [f64; 3], what: &str) -> f64 {
    let (mut z2, mut n) = (0f64, 0u32);
    for y in 0..est.image.height {
        for x in 0..est.image.width {
            let e = expected(x, y);
            let m = est.image.get(x, y);
            let v = est.variance_of_mean.get(x, y);
            for c in 0..3 {
                let diff = m[c] as f64 - e[c];
                if v[c] > 0.0 {
                    let z = diff / (v[c] as f64).sqrt();
                    assert!(
                        z.abs() < 5.0,
                        "{what}: pixel ({x}, {y}) channel {c}: {} vs {} (z = {z})",
                        m[c],
                        e[c]
                    );
                    z2 += z * z;
                    n += 1;
                } else {
                    // Every sample gave the same value: for an event of probability p the chance
                    // of that is p^spp, so p >= 1 - 12/spp except once in e^12 (160,000).
                    let tol = 12.0 / est.samples as f64 * e[c].abs() + 1e-5 * e[c].abs().max(1e-3);
                    assert!(
                        diff.abs() <= tol,
                        "{what}: pixel ({x}, {y}): {} vs {}",
                        m[c],
                        e[c]
                    );
                }
            }
        }
    }
    if n > 0 { z2 / n as f64 } else { 0.0 }
}

#[test]
fn pure_absorber_transmits_sky_times_exp_minus_tau() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "pure_absorber_transmits_sky_times_exp_minus_tau",
        GpuContext::new(),
    ) else {
        return;
    };
    let sky = [0.5f32, 1.0, 2.0];
    let eps = 2.0f32;
    let s = settings(|sc| {
        sc.volume.density_scale = eps;
        sc.medium.albedo = [0.0; 3];
        sc.sky.radiance = sky;
        sc.sun.intensity = [0.0; 3];
        sc.camera.position = [0.4, 0.5, 2.2];
        sc.camera.fov_y_degrees = 40.0;
    });
    let est = render(
        &ctx,
        &procedural::constant([8, 8, 8], 1.0),
        &s,
        256,
        1,
        Majorant::default(),
    );
    let cam = s.camera;
    let z2 = check_z(
        &est,
        &|x, y| {
            footprint(&cam, 16, 16, x, y, 16, |d| {
                let t = (-(eps as f64) * chord(cam.origin, d, [-0.5; 3], [0.5; 3])).exp();
                sky.map(|c| c as f64 * t)
            })
        },
        "absorber",
    );
    eprintln!("pure absorber: mean z^2 = {z2:.3}");
    assert!((0.7..1.4).contains(&z2), "{z2}");
    assert_eq!(est.stats.step_capped, 0);
}

/// With albedo 1 and a constant sky every path that escapes carries exactly the sky, so the
/// escape-only estimator gives the sky in every pixel to rounding.
#[test]
fn white_furnace_returns_exactly_the_sky() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("white_furnace_returns_exactly_the_sky", GpuContext::new())
    else {
        return;
    };
    let sky = [1.0f32, 0.5, 0.25];
    let s = furnace_settings(sky);
    let est = render_with(
        &ctx,
        &procedural::cumulus(32, 3),
        &s,
        16,
        7,
        Majorant::default(),
        EnvironmentSampling::EscapeOnly,
    );
    // Energy is lost only at the bounce cap (1024 vertices): none may reach it here.
    assert_eq!((est.stats.bounce_capped, est.stats.step_capped), (0, 0));
    for p in &est.image.pixels {
        for c in 0..3 {
            assert!((p[c] - sky[c]).abs() <= 1e-5 * sky[c], "{p:?} vs {sky:?}");
        }
    }
    eprintln!(
        "white furnace: {} paths, {:.1} vertices per path, none capped",
        est.stats.paths,
        est.stats.vertices as f64 / est.stats.paths as f64
    );
    assert!(
        est.stats.vertices > 2 * est.stats.paths,
        "the medium must scatter many times"
    );
}

/// Rays that miss the medium see the map as its CPU twin `EnvMap::lookup` evaluates it,
/// bilinearly as Mitsuba's envmap: across a 128 x 64 map's horizon (bright above, dark below)
/// the image ramps through the values between, rather than stepping. Pixel centres, no medium:
/// each pixel is one lookup, so the GPU and the CPU agree to float rounding (1e-3 relative:
/// the shaders' accurate atan2 and acos against Rust's).
#[test]
fn escaped_rays_see_the_map_bilinearly_as_the_cpu_twin() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "escaped_rays_see_the_map_bilinearly_as_the_cpu_twin",
        GpuContext::new(),
    ) else {
        return;
    };
    let (w, h) = (128u32, 64u32);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let v = if y < h / 2 { 1.0 } else { 0.1 };
            [v, v * (1.0 + x as f32 / w as f32), 0.5]
        })
        .collect();
    let mut s = settings(|sc| {
        sc.camera.width = 32;
        sc.camera.height = 32;
        sc.camera.position = [0.0, 0.0, 3.0];
        sc.camera.look_at = [0.0, 0.0, 0.0];
        sc.camera.fov_y_degrees = 20.0;
        sc.volume.density_scale = 0.0;
        sc.sun.intensity = [0.0; 3];
    });
    let map = Arc::new(EnvMap::new("horizon", w, h, texels).unwrap());
    s.sky = Sky {
        source: SkySource::Map(map.clone()),
        intensity: 1.0,
        rotation_degrees: 0.0,
    };
    let mut volume = GpuScene::new(&ctx, &procedural::constant([2, 2, 2], 1.0)).unwrap();
    let est = PathTracer::new(&ctx)
        .unwrap()
        .render(
            &ctx,
            &mut volume,
            &s,
            Sampling {
                spp: 1,
                seed: 1,
                jitter: false,
            },
            |_, _| {},
        )
        .unwrap();
    let (mut worst, mut between) = (0f32, 0);
    for py in 0..s.height {
        for px in 0..s.width {
            let d = s
                .camera
                .ray(s.width, s.height, px as f32 + 0.5, py as f32 + 0.5);
            let want = map.lookup(d);
            let got = est.image.pixels[(px + s.width * py) as usize];
            for c in 0..3 {
                worst = worst.max((got[c] - want[c]).abs() / want[c].max(1e-3));
            }
            between += usize::from(want[0] > 0.15 && want[0] < 0.95);
        }
    }
    assert!(
        worst < 1e-3,
        "GPU against CPU lookups: worst relative difference {worst}"
    );
    // The 20-degree view spans about 11 rows of the map: the ramp covers a row's height, so a
    // 32-px image has pixel rows inside it (a nearest lookup would give none).
    assert!(
        between >= s.width as usize,
        "{between} pixels between the two halves"
    );
}

fn furnace_settings(sky: [f32; 3]) -> RenderSettings {
    settings(|sc| {
        sc.volume.density_scale = 80.0;
        sc.medium.albedo = [1.0; 3];
        sc.medium.g = 0.6;
        sc.sky.radiance = sky;
        sc.sun.intensity = [0.0; 3];
    })
}

/// The same furnace with environment next-event estimation and MIS (the default estimator): no
/// longer exact path by path, so each pixel is tested against the sky by its z-score (bounds as
/// in the module docs), and the image mean against the sky by its standard error (4 sigma).
#[test]
fn white_furnace_with_environment_sampling_equals_the_sky_within_error_bars() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "white_furnace_with_environment_sampling_equals_the_sky_within_error_bars",
        GpuContext::new(),
    ) else {
        return;
    };
    let sky = [1.0f32, 0.5, 0.25];
    let s = furnace_settings(sky);
    let est = render(
        &ctx,
        &procedural::cumulus(32, 3),
        &s,
        256,
        8,
        Majorant::default(),
    );
    assert_eq!(est.stats.bounce_capped, 0);
    let z2 = check_z(&est, &|_, _| sky.map(|c| c as f64), "furnace");
    let n = est.image.pixels.len() as f64;
    for c in 0..3 {
        let mean = est.image.pixels.iter().map(|p| p[c] as f64).sum::<f64>() / n;
        let se = est
            .variance_of_mean
            .pixels
            .iter()
            .map(|v| v[c] as f64)
            .sum::<f64>()
            .sqrt()
            / n;
        eprintln!(
            "furnace with environment sampling: channel {c} mean {mean:.6} +- {se:.2e} (sky {})",
            sky[c]
        );
        assert!(
            (mean - sky[c] as f64).abs() <= 4.0 * se + 1e-7,
            "channel {c}: {mean} vs {}",
            sky[c]
        );
    }
    eprintln!("furnace with environment sampling: mean z^2 = {z2:.3}");
    assert!((0.7..1.4).contains(&z2), "{z2}");
}

/// A map with a small bright patch (a sun-like lobe) over a dim sky, lighting a cloud of albedo
/// 0.9: next-event estimation with MIS and the escape-only estimator must agree within their
/// error bars (mean z^2 of their difference, bounds as in the module docs), and sampling the map
/// must cost less variance. The variance ratio is printed.
#[test]
fn environment_sampling_matches_escape_only_with_less_variance() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "environment_sampling_matches_escape_only_with_less_variance",
        GpuContext::new(),
    ) else {
        return;
    };
    let (w, h) = (64u32, 32u32);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (12..20).contains(&x) && (6..12).contains(&y) {
                [8.0, 7.0, 6.0]
            } else {
                [0.1, 0.15, 0.3]
            }
        })
        .collect();
    let map = EnvMap::new("test map", w, h, texels).unwrap();
    let mut s = settings(|sc| {
        sc.volume.density_scale = 40.0;
        sc.medium.albedo = [0.9; 3];
        sc.medium.g = 0.5;
        sc.sun.intensity = [0.0; 3];
    });
    s.sky = Sky {
        source: SkySource::Map(Arc::new(map)),
        intensity: 1.0,
        rotation_degrees: 30.0,
    };
    let grid = procedural::cumulus(32, 5);
    let nee = render_with(
        &ctx,
        &grid,
        &s,
        256,
        31,
        Majorant::default(),
        EnvironmentSampling::NextEventMis,
    );
    let escape = render_with(
        &ctx,
        &grid,
        &s,
        256,
        32,
        Majorant::default(),
        EnvironmentSampling::EscapeOnly,
    );
    let (z2, zmax) = z2_between(&nee, &escape);
    let mean = |e: &ReferenceEstimate| e.image.mean();
    eprintln!(
        "image means: NEE {:?}, escape only {:?}",
        mean(&nee),
        mean(&escape)
    );
    let variance = |e: &ReferenceEstimate| {
        e.variance_of_mean
            .pixels
            .iter()
            .map(|v| (v[0] + v[1] + v[2]) as f64)
            .sum::<f64>()
    };
    let ratio = variance(&escape) / variance(&nee);
    eprintln!(
        "environment sampling vs escape only: mean z^2 = {z2:.3}, max |z| = {zmax:.2}; escape-only variance / NEE variance = {ratio:.2}"
    );
    assert!((0.7..1.4).contains(&z2) && zmax < 6.0, "{z2} {zmax}");
    assert!(
        ratio > 1.5,
        "environment sampling must lower the variance: {ratio}"
    );
}

#[test]
fn single_scattering_of_a_thin_slab_matches_the_closed_form() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "single_scattering_of_a_thin_slab_matches_the_closed_form",
        GpuContext::new(),
    ) else {
        return;
    };
    // A 1 x 0.125 x 1 slab (32 x 4 x 32 cubic voxels), seen from above, sun from above-side.
    let grid = procedural::constant([32, 4, 32], 1.0);
    let (eps, albedo, g) = (2.0f32, [0.9f32, 0.6, 0.3], 0.5f32);
    let l = [0.3f32, 0.8, 0.2];
    let s = {
        let mut s = settings(|sc| {
            sc.volume.density_scale = eps;
            sc.medium.albedo = albedo;
            sc.medium.g = g;
            sc.sun.direction = l;
            sc.sun.intensity = [1.0, 2.0, 0.5];
            sc.camera.position = [0.0, 3.0, 0.0];
            sc.camera.up = [0.0, 0.0, -1.0];
            sc.camera.fov_y_degrees = 10.0;
        });
        s.max_bounces = 1;
        s
    };
    let est = render(&ctx, &grid, &s, 256, 3, Majorant::default());
    let lu = s.sun_direction;
    let h = 0.125f64;
    let cam = s.camera;
    let z2 = check_z(
        &est,
        &|x, y| {
            footprint(&cam, 16, 16, x, y, 8, |d| {
                let wy = (d[1] as f64).abs();
                let mu_l = lu[1] as f64;
                let k = 1.0 + wy / mu_l;
                let s_max = h / wy;
                let cos = (d[0] * lu[0] + d[1] * lu[1] + d[2] * lu[2]) as f64;
                let hg = (1.0 - (g * g) as f64)
                    / (4.0 * (1.0 + (g * g) as f64 - 2.0 * g as f64 * cos).powf(1.5));
                let e = eps as f64;
                let integral = (1.0 - (-e * s_max * k).exp()) / (e * k);
                [0, 1, 2].map(|c| albedo[c] as f64 * e * hg * s.sun_intensity[c] as f64 * integral)
            })
        },
        "slab",
    );
    eprintln!(
        "single-scattering slab: mean z^2 = {z2:.3}, centre pixel {:?}",
        est.image.get(8, 8)
    );
    assert!((0.7..1.4).contains(&z2), "{z2}");
}

fn z2_between(a: &ReferenceEstimate, b: &ReferenceEstimate) -> (f64, f64) {
    let (mut z2, mut n, mut zmax) = (0f64, 0u32, 0f64);
    for i in 0..a.image.pixels.len() {
        for c in 0..3 {
            let v = a.variance_of_mean.pixels[i][c] as f64 + b.variance_of_mean.pixels[i][c] as f64;
            if v > 0.0 {
                let z = (a.image.pixels[i][c] - b.image.pixels[i][c]) as f64 / v.sqrt();
                z2 += z * z;
                zmax = zmax.max(z.abs());
                n += 1;
            }
        }
    }
    (z2 / n as f64, zmax)
}

fn cloud_settings() -> RenderSettings {
    let mut s = settings(|sc| {
        sc.volume.density_scale = 48.0;
        sc.medium.albedo = [1.0, 0.95, 0.8];
        sc.sky.radiance = [0.05, 0.1, 0.2];
        sc.sun.direction = [1.0, 0.4, 0.2];
    });
    s.width = 24;
    s.height = 24;
    s
}

#[test]
fn independent_seeds_agree_within_their_error_bars() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "independent_seeds_agree_within_their_error_bars",
        GpuContext::new(),
    ) else {
        return;
    };
    let grid = procedural::cumulus(32, 5);
    let s = cloud_settings();
    let a = render(&ctx, &grid, &s, 192, 11, Majorant::default());
    let b = render(&ctx, &grid, &s, 192, 12, Majorant::default());
    assert!(!a.image.has_non_finite());
    let (z2, zmax) = z2_between(&a, &b);
    eprintln!(
        "seeds 11 vs 12: mean z^2 = {z2:.3}, max |z| = {zmax:.2}, bounce-capped paths {}",
        a.stats.bounce_capped
    );
    assert!((0.7..1.4).contains(&z2) && zmax < 6.0, "{z2} {zmax}");
    assert_ne!(
        a.image, b.image,
        "different seeds must give different samples"
    );
}

#[test]
fn majorant_grid_changes_speed_not_the_image() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "majorant_grid_changes_speed_not_the_image",
        GpuContext::new(),
    ) else {
        return;
    };
    let grid = procedural::cumulus(32, 5);
    let s = cloud_settings();
    let a = render(&ctx, &grid, &s, 192, 21, Majorant::Grid(8));
    let b = render(&ctx, &grid, &s, 192, 22, Majorant::Global);
    let (z2, zmax) = z2_between(&a, &b);
    eprintln!(
        "majorant grid vs global: mean z^2 = {z2:.3}, max |z| = {zmax:.2}; density lookups {} vs {} ({:.2}x fewer), {:.2} s vs {:.2} s",
        a.stats.lookups,
        b.stats.lookups,
        b.stats.lookups as f64 / a.stats.lookups as f64,
        a.stats.seconds,
        b.stats.seconds
    );
    assert!((0.7..1.4).contains(&z2) && zmax < 6.0, "{z2} {zmax}");
    assert!(a.stats.lookups < b.stats.lookups, "the grid must skip work");
}

/// A grid handed over sparse (its leaves, placed at another index origin) is the same medium
/// on the GPU as the dense box: the same bricks, so the same image at the same seed, bit for
/// bit.
#[test]
fn a_sparse_grid_renders_as_its_dense_box() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("a_sparse_grid_renders_as_its_dense_box", GpuContext::new())
    else {
        return;
    };
    let grid = procedural::cumulus(32, 5);
    let sparse = mrpnn_volume::SparseGrid::from_dense(&grid);
    // The dense box is the sparse grid's active box (the cumulus is zero at its faces).
    let boxed = sparse.to_dense().unwrap();
    let s = cloud_settings();
    let a = render(&ctx, &boxed, &s, 32, 31, Majorant::default());
    let b = render(&ctx, &sparse, &s, 32, 31, Majorant::default());
    assert!(
        a.image
            .pixels
            .iter()
            .any(|p| mrpnn_imaging::luminance(*p) > 0.01)
    );
    assert_eq!(a.image, b.image, "sparse and dense media differ");
}

/// `grid` resampled axis-aligned into its own world bounding box at `per_unit` voxels per
/// world unit: each voxel the trilinear read of `grid` at its centre as placed (zero outside
/// the grid's box), its voxel size that box's size over its count, so that both grids have the
/// same placement.
fn resampled_axis_aligned(grid: &DenseGrid, per_unit: f32) -> DenseGrid {
    let p = grid.placement();
    let size = p.size();
    let dims = size.map(|s| (s * per_unit).ceil() as usize);
    let d = grid.dims().map(|v| v as f32);
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = [i, j, k];
                let world =
                    [0, 1, 2].map(|a| p.min[a] + (c[a] as f32 + 0.5) / dims[a] as f32 * size[a]);
                let q = p.grid_point(world);
                let inside = (0..3).all(|a| q[a] >= 0.0 && q[a] <= d[a]);
                data.push(if inside {
                    twin::trilinear_clamp(grid, q)
                } else {
                    0.0
                });
            }
        }
    }
    let voxel = [0, 1, 2].map(|a| size[a] as f64 / dims[a] as f64);
    let out = DenseGrid::with_voxel_size(dims, voxel, data).unwrap();
    let q = out.placement();
    for a in 0..3 {
        assert!((q.min[a] - p.min[a]).abs() < 1e-5 && (q.max[a] - p.max[a]).abs() < 1e-5);
    }
    out
}

/// A rotated and a sheared (and non-uniformly scaled) grid, tracked through their affine map
/// in their own index space, against the same media resampled axis-aligned at three times
/// their resolution (tracked as boxes): the same images within error bars (mean z^2 as in the
/// module docs; the resampling's own error, trilinear of trilinear at a third of the spacing,
/// is far below a pixel's standard error at 192 samples). Against the unplaced grid they
/// differ, so the comparison sees the transform.
#[test]
fn rotated_and_sheared_grids_render_as_their_resampled_box() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "rotated_and_sheared_grids_render_as_their_resampled_box",
        GpuContext::new(),
    ) else {
        return;
    };
    let base = procedural::cumulus(32, 5);
    let s = cloud_settings();
    let plain = render(&ctx, &base, &s, 192, 41, Majorant::default());
    // 40 degrees about (1, 2, 0.5) / |.|, and a shear of y into x and of z into y.
    let (axis, angle) = (Vec3::new(1.0, 2.0, 0.5).normalize(), 40f64.to_radians());
    let rotation = glam::DMat3::from_axis_angle(axis.as_dvec3(), angle);
    let rotated = [0, 1, 2].map(|a| rotation.col(a).to_array());
    let sheared = [[1.0, 0.0, 0.0], [0.6, 1.0, 0.0], [0.0, 0.3, 0.9]];
    for (name, steps) in [("rotated", rotated), ("sheared", sheared)] {
        let axes = VoxelAxes::new(steps).unwrap();
        let grid = DenseGrid::with_axes(base.dims(), axes, base.data().to_vec()).unwrap();
        let per_unit = 3.0 * grid.placement().voxels_per_unit();
        let boxed = resampled_axis_aligned(&grid, per_unit);
        let a = render(&ctx, &grid, &s, 192, 42, Majorant::default());
        let b = render(&ctx, &boxed, &s, 192, 43, Majorant::default());
        assert!(!a.image.has_non_finite());
        let (z2, zmax) = z2_between(&a, &b);
        let (z2_plain, _) = z2_between(&a, &plain);
        eprintln!(
            "{name} grid vs its resampled box of {:?} voxels: mean z^2 = {z2:.3}, max |z| = {zmax:.2}; against the unplaced grid mean z^2 = {z2_plain:.1}",
            boxed.dims()
        );
        assert!(
            (0.7..1.4).contains(&z2) && zmax < 6.0,
            "{name}: {z2} {zmax}"
        );
        assert!(
            z2_plain > 3.0,
            "{name}: the transform made no difference ({z2_plain})"
        );
    }
}

#[test]
fn bad_render_parameters_are_errors() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("bad_render_parameters_are_errors", GpuContext::new())
    else {
        return;
    };
    let mut volume = GpuScene::new(&ctx, &procedural::constant([2, 2, 2], 1.0)).unwrap();
    let pt = PathTracer::new(&ctx).unwrap();
    let s = settings(|_| {});
    assert!(
        pt.render(
            &ctx,
            &mut volume,
            &s,
            Sampling {
                spp: 0,
                seed: 1,
                jitter: true
            },
            |_, _| {}
        )
        .is_err()
    );
    let huge = RenderSettings {
        width: 8192,
        height: 8192,
        ..s
    };
    let e = pt
        .render(
            &ctx,
            &mut volume,
            &huge,
            Sampling {
                spp: 1,
                seed: 1,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("8192 x 8192"), "{e}");
    let _ = Image::new(1, 1);
}
