//! Sky light through the network (algorithm.md section 6) against the path tracer, on a small
//! cloud at a small size with the shipped weights.
//!
//! Tolerances: with FG (shipped until 2026-12-25) the default cloud's sky-only image at 64^2
//! is 3.6% dark against 4096 spp (`mrpnn bench-sky`, docs/sky.md); here (a 32^3 cloud, 32^2, 64 frames against
//! 256 spp, whose mean is known to ~0.3%) the brightness must be within 15% and the error far
//! below that of leaving the sky out of the network. Sun and sky together must add up: the
//! estimator is linear in the lights, so the mean of the combined image equals the sum of the
//! means of the two alone up to their noise (a lost pair term, as a race in the resolve pass
//! would cause, shows as a deficit of the sky's share).

use mrpnn_imaging::{Image, compare};
use mrpnn_nn::Weights;
use mrpnn_render::{
    GpuContext, GpuScene, NetworkMode, NeuralKernel, PathTracer, Products, RenderSettings,
    Sampling, Sky,
};
use mrpnn_scene::Scene;
use mrpnn_volume::procedural;

fn settings(sun: [f32; 3], sky: [f32; 3], k: u32) -> RenderSettings {
    let mut scene = Scene::default_scene();
    scene.camera.width = 32;
    scene.camera.height = 32;
    scene.volume.density_scale = 64.0;
    let mut s = RenderSettings::from_scene(&scene);
    s.sun_intensity = sun;
    s.sky = Sky::constant(sky);
    s.sky_directions = k;
    s
}

fn mrpnn(ctx: &GpuContext, scene: &mut GpuScene, s: &RenderSettings) -> Image {
    let weights = Weights::load(&mrpnn_nn::resolve_weights_path(None).unwrap()).unwrap();
    let kernel = NeuralKernel::new(ctx).unwrap();
    let net = kernel.upload_weights(ctx, &weights);
    scene.prepare(ctx, s, Products::Mrpnn).unwrap();
    kernel
        .render(ctx, scene, &net, s, 64, 3, NetworkMode::Enabled, |_, _| {})
        .unwrap()
}

fn mean_luminance(image: &Image) -> f64 {
    image
        .pixels
        .iter()
        .map(|p| mrpnn_imaging::luminance(*p) as f64)
        .sum::<f64>()
        / image.pixels.len() as f64
}

#[test]
fn sky_light_through_the_network_matches_the_path_tracer() {
    let test = "sky_light_through_the_network_matches_the_path_tracer";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let mut scene = GpuScene::new(&ctx, &procedural::cumulus(32, 4)).unwrap();
    let sky = [0.5f32, 0.7, 1.0];
    let s = settings([0.0; 3], sky, 8);
    let reference = PathTracer::new(&ctx)
        .unwrap()
        .render(
            &ctx,
            &mut scene,
            &s,
            Sampling {
                spp: 256,
                seed: 5,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap()
        .image;
    let ours = compare(&mrpnn(&ctx, &mut scene, &s), &reference).unwrap();
    let left_out = compare(
        &mrpnn(&ctx, &mut scene, &settings([0.0; 3], sky, 0)),
        &reference,
    )
    .unwrap();
    eprintln!(
        "sky only: ours tm-RMSE x100 {:.2}, brightness x{:.3}; sky left out of the network {:.2}, x{:.3}",
        ours.tonemapped_rmse_x100,
        ours.mean_ratio,
        left_out.tonemapped_rmse_x100,
        left_out.mean_ratio
    );
    assert!(
        (0.85..1.15).contains(&ours.mean_ratio),
        "{}",
        ours.mean_ratio
    );
    assert!(
        ours.tonemapped_rmse_x100 * 3.0 < left_out.tonemapped_rmse_x100,
        "{} vs {}",
        ours.tonemapped_rmse_x100,
        left_out.tonemapped_rmse_x100
    );
}

#[test]
fn sun_and_sky_terms_add_up() {
    let test = "sun_and_sky_terms_add_up";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let mut scene = GpuScene::new(&ctx, &procedural::cumulus(32, 4)).unwrap();
    let sky = [0.3f32, 0.4, 0.6];
    let both = mean_luminance(&mrpnn(&ctx, &mut scene, &settings([1.0; 3], sky, 8)));
    let sun = mean_luminance(&mrpnn(&ctx, &mut scene, &settings([1.0; 3], [0.0; 3], 8)));
    let sky_only = mean_luminance(&mrpnn(&ctx, &mut scene, &settings([0.0; 3], sky, 8)));
    // The sky alone includes the background it lights; the sum counts it once.
    let background = mean_luminance(&mrpnn(&ctx, &mut scene, &settings([0.0; 3], sky, 0)))
        - mean_luminance(&mrpnn(&ctx, &mut scene, &settings([0.0; 3], [0.0; 3], 0)));
    eprintln!(
        "sun + sky {both:.5}; sun {sun:.5} + sky {sky_only:.5} = {:.5}",
        sun + sky_only
    );
    assert!(
        sky_only - background > 0.1 * sky_only,
        "the sky must light the cloud"
    );
    let rel = (both / (sun + sky_only) - 1.0).abs();
    assert!(rel < 0.02, "sun + sky {both} vs the sum {}", sun + sky_only);
}

/// A daylight sky's directions stay while its sun moves a little (the sky slots are
/// reweighted, their optical depths kept) and are drawn again past the limit
/// (`REDRAW_DEGREES`, algorithm.md section 6); a sky that does not follow the sun keeps them
/// whatever the sun does.
#[test]
fn a_small_sun_move_keeps_the_daylight_skys_directions() {
    let test = "a_small_sun_move_keeps_the_daylight_skys_directions";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let at = |degrees: f32, sky: &Sky| {
        let mut s = settings([1.0; 3], [0.0; 3], 4);
        let a = degrees.to_radians();
        s.sun_direction = [a.sin(), a.cos(), 0.0];
        s.sky = sky.clone();
        s
    };
    let daylight = Sky {
        source: mrpnn_render::SkySource::Daylight { turbidity: 3.0 },
        intensity: 1.0,
        rotation_degrees: 0.0,
    };
    let mut scene = GpuScene::new(&ctx, &procedural::cumulus(32, 4)).unwrap();
    let built = |scene: &GpuScene| scene.counts().sky_optical_depths;
    scene
        .prepare(&ctx, &at(30.0, &daylight), Products::Mrpnn)
        .unwrap();
    assert_eq!(built(&scene), 4);
    scene
        .prepare(&ctx, &at(35.0, &daylight), Products::Mrpnn)
        .unwrap();
    scene
        .prepare(&ctx, &at(45.0, &daylight), Products::Mrpnn)
        .unwrap();
    assert_eq!(
        built(&scene),
        4,
        "moves within 20 degrees keep the sky's slots"
    );
    scene
        .prepare(&ctx, &at(55.0, &daylight), Products::Mrpnn)
        .unwrap();
    assert_eq!(built(&scene), 8, "25 degrees from the drawing: drawn again");
    let constant = Sky::constant([0.2, 0.3, 0.5]);
    scene
        .prepare(&ctx, &at(55.0, &constant), Products::Mrpnn)
        .unwrap();
    let after = built(&scene);
    scene
        .prepare(&ctx, &at(120.0, &constant), Products::Mrpnn)
        .unwrap();
    assert_eq!(
        built(&scene),
        after,
        "a constant sky does not follow the sun"
    );
}
