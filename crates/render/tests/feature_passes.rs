//! The three precomputed passes on the GPU against their CPU twins and closed forms.

use mrpnn_render::features::density_mips::{self, ResampleParams};
use mrpnn_render::features::phase_lut::{self, PhaseLutParams, phase_lut_nodes};
use mrpnn_render::features::phase_series;
use mrpnn_render::features::transmittance_fields;
use mrpnn_render::{FeatureInputs, GpuContext, GpuScene, Products, sizes, twin};
use mrpnn_testkit::Lcg;
use mrpnn_volume::{DenseGrid, VoxelAxes, procedural};

/// Inputs for tests of the density mips alone.
const ANY_INPUTS: FeatureInputs = FeatureInputs {
    light: [0.0, 1.0, 0.0],
    density_scale: 1.0,
    g: 0.0,
};

/// `grid` on the GPU with its features built for `inputs`.
fn built(ctx: &GpuContext, grid: &DenseGrid, inputs: &FeatureInputs) -> GpuScene {
    let mut scene = GpuScene::new(ctx, grid).unwrap();
    scene.prepare(ctx, inputs, Products::Mrpnn).unwrap();
    scene
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn density_mips_match_cpu_twin() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip("density_mips_match_cpu_twin", GpuContext::new())
    else {
        return;
    };
    // A cubic non-power-of-two cloud, a non-cubic grid with anisotropic voxels, and a cloud
    // on rotated, sheared voxels (resampled as placed).
    let slab = DenseGrid::with_voxel_size(
        [48, 20, 30],
        [1.0, 1.5, 1.0],
        (0..48u64 * 20 * 30)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0)
            .collect(),
    )
    .unwrap();
    let cloud = procedural::cumulus(40, 2);
    let steps = [[0.8, 0.5, 0.1], [-0.45, 0.9, 0.3], [0.2, -0.3, 1.1]];
    let sheared = DenseGrid::with_axes(
        cloud.dims(),
        VoxelAxes::new(steps).unwrap(),
        cloud.data().to_vec(),
    )
    .unwrap();
    // And the cloud in half floats, which the medium stores as f16 (losslessly).
    let halved = DenseGrid::new(
        cloud.dims(),
        cloud
            .data()
            .iter()
            .map(|v| half::f16::from_f32(*v).to_f32())
            .collect(),
    )
    .unwrap();
    for grid in [cloud, slab, sheared, halved] {
        let features = built(&ctx, &grid, &ANY_INPUTS);
        let want = density_mips::density_mips(&grid);
        for level in 0..sizes::MIP_LEVELS {
            let got = features.read_density_mip(&ctx, level).unwrap();
            let d = max_abs_diff(&got, &want[level as usize]);
            eprintln!(
                "dims {:?} mip {level}: max |GPU - CPU| = {d:e}",
                grid.dims()
            );
            assert!(d <= 1e-5, "mip {level}: {d}");
        }
    }
}

#[test]
fn density_mips_supersample_large_grids() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("density_mips_supersample_large_grids", GpuContext::new())
    else {
        return;
    };
    // Longest axis 320 -> resampled at 512 and box-reduced to 256 (2^3 samples per voxel).
    let grid = DenseGrid::new(
        [320, 24, 40],
        (0..320u64 * 24 * 40)
            .map(|i| ((i * 104729) % 997) as f32 / 997.0)
            .collect(),
    )
    .unwrap();
    let placement = grid.placement();
    assert_eq!(ResampleParams::for_placement(&placement).supersample, 2);
    let features = built(&ctx, &grid, &ANY_INPUTS);
    let got = features.read_density_mip(&ctx, 0).unwrap();
    let mut rng = Lcg(5);
    let n = sizes::MIP0_RESOLUTION;
    let mut worst = 0f32;
    for _ in 0..20000 {
        let id = [rng.below(n), 112 + rng.below(32), 96 + rng.below(64)];
        let want = density_mips::mip0_voxel(&grid, &placement, id);
        let have = got[(id[0] + n * (id[1] + n * id[2])) as usize];
        worst = worst.max((want - have).abs());
    }
    eprintln!("supersampled mip 0: max |GPU - CPU| over 20000 voxels = {worst:e}");
    assert!(worst <= 1e-5, "{worst}");
}

#[test]
fn mips_of_a_constant_grid_are_constant() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("mips_of_a_constant_grid_are_constant", GpuContext::new())
    else {
        return;
    };
    let features = built(&ctx, &procedural::constant([24, 24, 24], 0.7), &ANY_INPUTS);
    for level in 0..sizes::MIP_LEVELS {
        let got = features.read_density_mip(&ctx, level).unwrap();
        let d = got.iter().map(|v| (v - 0.7).abs()).fold(0.0, f32::max);
        assert!(d <= 1e-6, "mip {level}: max |v - 0.7| = {d}");
    }
}

#[test]
fn transmittance_matches_cpu_twin() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip("transmittance_matches_cpu_twin", GpuContext::new())
    else {
        return;
    };
    let grid = procedural::cumulus(32, 4);
    let inputs = FeatureInputs {
        light: [0.3, 0.8, -0.5],
        density_scale: 100.0,
        g: 0.5,
    };
    let light = inputs.validate().unwrap();
    let features = built(&ctx, &grid, &inputs);
    let mips = density_mips::density_mips(&grid);
    let mut attenuated = 0;
    for level in 0..sizes::TRANSMITTANCE_LEVELS {
        let want =
            transmittance_fields::transmittance_level(&mips, light, inputs.density_scale, level);
        let got = features.read_transmittance(&ctx, level).unwrap();
        let worst = max_abs_diff(&got, &want);
        attenuated += want.iter().filter(|&&t| t < 0.9).count();
        eprintln!("transmittance level {level}: max |GPU - CPU| = {worst:e}");
        // f32 sums in a different order (the GPU's trilinear weights and exp): a few ulps of
        // optical depth, accumulated over up to 128 slabs.
        assert!(worst <= 1e-4, "level {level}: {worst}");
    }
    assert!(
        attenuated > 1000,
        "the test volume must actually attenuate: {attenuated}"
    );
}

/// Largest and mean |propagated - marched| transmittance over the voxels of every level that
/// the march twin is evaluated at (all of a level up to 32^3, 4000 random voxels above).
fn propagation_against_march(
    grid: &DenseGrid,
    light: [f32; 3],
    density_scale: f32,
) -> Vec<(f32, f32)> {
    let mips = density_mips::density_mips(grid);
    let mut rng = Lcg(9);
    (0..sizes::TRANSMITTANCE_LEVELS)
        .map(|level| {
            let res = sizes::level_resolution(sizes::TRANSMITTANCE_RESOLUTION, level);
            let propagated =
                transmittance_fields::transmittance_level(&mips, light, density_scale, level);
            let ids: Vec<[u32; 3]> = if res <= 32 {
                (0..res * res * res)
                    .map(|i| [i % res, (i / res) % res, i / (res * res)])
                    .collect()
            } else {
                (0..4000)
                    .map(|_| [rng.below(res), rng.below(res), rng.below(res)])
                    .collect()
            };
            let diffs: Vec<f32> = ids
                .iter()
                .map(|id| {
                    let march =
                        transmittance_fields::march_voxel(&mips, light, density_scale, level, *id);
                    (propagated[(id[0] + res * (id[1] + res * id[2])) as usize] - march).abs()
                })
                .collect();
            let worst = diffs.iter().copied().fold(0.0, f32::max);
            (worst, diffs.iter().sum::<f32>() / diffs.len() as f32)
        })
        .collect()
}

/// The propagation (the pass) against the 128-step march the shipped weights were trained
/// with, on a dense cloud at the training density scale, for an axis-aligned, a diagonal and
/// two oblique lights (oblique ones interpolate between texels at every slab). The bounds are
/// the measured figures rounded up (docs/performance.md, "Transmittance fields").
#[test]
fn transmittance_propagation_is_within_tolerance_of_the_march() {
    let grid = procedural::cumulus(64, 4);
    for light in [
        [1.0f32, 0.0, 0.0],
        [0.577_350_3, 0.577_350_3, 0.577_350_3],
        [0.3, 0.8, -0.5],
        [-0.9, 0.2, 0.38],
    ] {
        let n = (light.iter().map(|v| v * v).sum::<f32>()).sqrt();
        let light = light.map(|v| v / n);
        for (level, (worst, mean)) in propagation_against_march(&grid, light, 128.0)
            .into_iter()
            .enumerate()
        {
            eprintln!("light {light:?} level {level}: max {worst:.5}, mean {mean:.6}");
            assert!(
                worst <= TOLERANCE_MAX,
                "level {level}: max |propagated - march| = {worst}"
            );
            assert!(
                mean <= TOLERANCE_MEAN,
                "level {level}: mean |propagated - march| = {mean}"
            );
        }
    }
}

/// See [`transmittance_propagation_is_within_tolerance_of_the_march`].
const TOLERANCE_MAX: f32 = 0.08;
/// See [`transmittance_propagation_is_within_tolerance_of_the_march`].
const TOLERANCE_MEAN: f32 = 0.0015;

#[test]
fn transmittance_of_a_homogeneous_cube_is_exp_minus_tau() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "transmittance_of_a_homogeneous_cube_is_exp_minus_tau",
        GpuContext::new(),
    ) else {
        return;
    };
    let mut features = GpuScene::new(&ctx, &procedural::constant([16, 16, 16], 1.0)).unwrap();
    let eps = 6.0f32;
    for light in [[1.0f32, 0.0, 0.0], [0.0, -1.0, 0.0]] {
        features
            .prepare(
                &ctx,
                FeatureInputs {
                    light,
                    density_scale: eps,
                    g: 0.0,
                },
                Products::Mrpnn,
            )
            .unwrap();
        let got = features.read_transmittance(&ctx, 0).unwrap();
        let beta_eps = eps as f64 / sizes::BETA_BASE;
        let res = sizes::TRANSMITTANCE_RESOLUTION;
        // Mip 1 is 1 everywhere inside, ramping to 0.5 within half a mip-1 voxel (h) of the
        // faces; with right-endpoint sums of step delta, the optical depth is short by at most
        // beta*eps*(h/4 + delta/2).
        let h = 0.5 * 2.0 / sizes::MIP0_RESOLUTION as f64;
        let mut checked = 0;
        for k in 8..res - 8 {
            for j in 8..res - 8 {
                for i in 8..res - 8 {
                    let x = [i, j, k].map(|v| (v as f64 + 0.5) / res as f64 - 0.5);
                    let d = if light[0] > 0.0 {
                        0.5 - x[0]
                    } else {
                        x[1] + 0.5
                    };
                    let delta = d / sizes::TRANSMITTANCE_STEPS as f64;
                    let tau = beta_eps * d;
                    let t = got[(i + res * (j + res * k)) as usize] as f64;
                    let tol = beta_eps * (h / 4.0 + delta / 2.0) + 1e-5;
                    assert!(
                        (-t.ln() - tau).abs() <= tol,
                        "voxel ({i},{j},{k}): -ln T = {} vs tau {tau}",
                        -t.ln()
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 1_000_000);
    }
}

/// The phase LUT a scene holds: the Legendre series where it has the orders (uploaded as
/// computed), the quadrature pass beyond (|g| above about 0.98: against its CPU twin); row 0
/// (half-angle 0.06 degrees) is hg itself, and g = 0 is exactly 1/4.
#[test]
fn phase_lut_matches_cpu_twin_and_closed_forms() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "phase_lut_matches_cpu_twin_and_closed_forms",
        GpuContext::new(),
    ) else {
        return;
    };
    let mut features = GpuScene::new(&ctx, &procedural::constant([4, 4, 4], 1.0)).unwrap();
    let nodes = phase_lut_nodes();
    let n = sizes::PHASE_LUT_RESOLUTION;
    let at = |g| FeatureInputs {
        light: [0.0, 1.0, 0.0],
        density_scale: 1.0,
        g,
    };
    for g in [0.857f32, -0.5, 0.005, 0.95, 0.99, -0.985] {
        features.prepare(&ctx, at(g), Products::Mrpnn).unwrap();
        let got = features.read_phase_lut(&ctx).unwrap();
        match phase_series::phase_lut(g) {
            Some(series) => assert_eq!(got, series, "g {g}: the series as computed"),
            None => {
                let p = PhaseLutParams::new(g);
                let mut worst = 0f32;
                for j in (0..n).step_by(7) {
                    for i in (0..n).step_by(7) {
                        let want = phase_lut::phase_lut_texel(&p, &nodes, i, j);
                        let have = got[(i + n * j) as usize];
                        worst = worst.max((want - have).abs() / want.abs().max(1.0));
                    }
                }
                eprintln!("phase LUT g = {g}: max |GPU - CPU| / max(1, |CPU|) = {worst:e}");
                assert!(worst <= 1e-4, "g {g}: {worst}");
            }
        }
        let mut row0 = 0f64;
        for i in 0..n {
            let c = (i as f32 + 0.5) / n as f32 * 2.0 - 1.0;
            let hg = twin::hg_pi(c, g) as f64;
            row0 = row0.max((got[i as usize] as f64 - hg).abs() / hg);
        }
        eprintln!("phase LUT g = {g}: row 0 vs hg(c): max relative difference {row0:e}");
        assert!(row0 <= 2e-3, "g {g}: {row0}");
    }
    assert!(
        phase_series::phase_lut(0.99).is_none(),
        "0.99 must run the pass"
    );
    features.prepare(&ctx, at(0.0), Products::Mrpnn).unwrap();
    let got = features.read_phase_lut(&ctx).unwrap();
    let d = got.iter().map(|v| (v - 0.25).abs()).fold(0.0, f32::max);
    assert!(d <= 1e-6, "g = 0: max |LUT - 1/4| = {d}");
}

#[test]
fn caches_rebuild_only_what_changed() {
    let Some(ctx) =
        mrpnn_testkit::gpu_or_skip("caches_rebuild_only_what_changed", GpuContext::new())
    else {
        return;
    };
    let a = procedural::constant([8, 8, 8], 0.5);
    let b = procedural::constant([8, 8, 8], 0.25);
    let base = FeatureInputs {
        light: [0.0, 1.0, 0.0],
        density_scale: 10.0,
        g: 0.5,
    };
    let counts = |f: &GpuScene| {
        let c = f.counts();
        (c.density_mips, c.transmittance_fields, c.phase_lut)
    };
    let mut features = GpuScene::new(&ctx, &a).unwrap();
    assert!(features.features_group().is_err(), "no features yet");
    features.prepare(&ctx, base, Products::Mrpnn).unwrap();
    assert_eq!(counts(&features), (1, 1, 1));
    assert!(
        !features.set_volume(&ctx, &a.clone()).unwrap(),
        "the same grid is not uploaded again"
    );
    let t = features.prepare(&ctx, base, Products::Mrpnn).unwrap();
    assert_eq!(t.describe(), "nothing rebuilt");
    assert_eq!(counts(&features), (1, 1, 1));
    let t = features
        .prepare(&ctx, FeatureInputs { g: 0.7, ..base }, Products::Mrpnn)
        .unwrap();
    assert!(t.phase_lut && !t.transmittance_fields);
    assert_eq!(counts(&features), (1, 1, 2), "g -> phase LUT only");
    features
        .prepare(
            &ctx,
            FeatureInputs {
                g: 0.7,
                light: [1.0, 1.0, 0.0],
                ..base
            },
            Products::Mrpnn,
        )
        .unwrap();
    assert_eq!(counts(&features), (1, 2, 2), "light -> transmittance only");
    features
        .prepare(
            &ctx,
            FeatureInputs {
                g: 0.7,
                light: [1.0, 1.0, 0.0],
                density_scale: 20.0,
            },
            Products::Mrpnn,
        )
        .unwrap();
    assert_eq!(
        counts(&features),
        (1, 3, 2),
        "density scale -> transmittance only"
    );
    features.set_volume(&ctx, &b).unwrap();
    features
        .prepare(
            &ctx,
            FeatureInputs {
                g: 0.7,
                light: [1.0, 1.0, 0.0],
                density_scale: 20.0,
            },
            Products::Mrpnn,
        )
        .unwrap();
    assert_eq!(
        counts(&features),
        (2, 4, 2),
        "volume -> mips and transmittance"
    );
    for bad in [
        FeatureInputs { g: 1.0, ..base },
        FeatureInputs {
            g: f32::NAN,
            ..base
        },
        FeatureInputs {
            density_scale: -1.0,
            ..base
        },
        FeatureInputs {
            light: [0.0; 3],
            ..base
        },
    ] {
        assert!(
            features.prepare(&ctx, bad, Products::Mrpnn).is_err(),
            "{bad:?}"
        );
    }
}

#[test]
fn a_loaded_phase_lut_replaces_the_pass_exactly() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "a_loaded_phase_lut_replaces_the_pass_exactly",
        GpuContext::new(),
    ) else {
        return;
    };
    let at = |g| FeatureInputs {
        light: [0.0, 1.0, 0.0],
        density_scale: 10.0,
        g,
    };
    // Built by the pass on one scene, installed into another volume's scene.
    let built_lut = built(&ctx, &procedural::constant([8, 8, 8], 0.5), &at(0.6))
        .read_phase_lut(&ctx)
        .unwrap();
    let mut scene = built(&ctx, &procedural::cumulus(16, 3), &at(-0.3));
    let other_lut = scene.read_phase_lut(&ctx).unwrap();
    assert!(max_abs_diff(&built_lut, &other_lut) > 0.01, "g 0.6 vs -0.3");
    scene.load_phase_lut(&ctx, 0.6, &built_lut).unwrap();
    let rebuilt = scene.prepare(&ctx, at(0.6), Products::Mrpnn).unwrap();
    assert!(!rebuilt.phase_lut, "the loaded LUT is used as it is");
    assert_eq!(scene.counts().phase_lut, 1);
    assert_eq!(scene.read_phase_lut(&ctx).unwrap(), built_lut);
    // Another g rebuilds as before.
    assert!(
        scene
            .prepare(&ctx, at(-0.3), Products::Mrpnn)
            .unwrap()
            .phase_lut
    );
    assert_eq!(scene.read_phase_lut(&ctx).unwrap(), other_lut);

    let n = sizes::PHASE_LUT_RESOLUTION as usize;
    let short = scene
        .load_phase_lut(&ctx, 0.6, &built_lut[1..])
        .unwrap_err();
    assert!(short.to_string().contains("512 x 512"), "{short}");
    let mut nan = built_lut.clone();
    nan[n + 3] = f32::NAN;
    let bad = scene.load_phase_lut(&ctx, 0.6, &nan).unwrap_err();
    assert!(
        bad.to_string().contains(&format!("texel {}", n + 3)),
        "{bad}"
    );
    let bad_g = scene.load_phase_lut(&ctx, 1.0, &built_lut).unwrap_err();
    assert!(bad_g.to_string().contains("(-1, 1)"), "{bad_g}");
    // A refused load leaves the scene's LUT and key alone.
    assert!(
        !scene
            .prepare(&ctx, at(-0.3), Products::Mrpnn)
            .unwrap()
            .phase_lut
    );
}
