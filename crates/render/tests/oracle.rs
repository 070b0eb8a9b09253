//! Oracle test: with the authors' weights our descriptor + network + kernel must reach the
//! authors' quality against our path tracer (algorithm.md sections 3-6 implemented exactly), and be far
//! better than single scattering alone. Needs shared/reference/mrpnn-official.safetensors.

use mrpnn_imaging::compare;
use mrpnn_render::{GpuContext, NetworkMode, RenderSettings, Renderer, Sampling};
use mrpnn_scene::Scene;
use mrpnn_volume::procedural;

#[test]
fn reference_weights_reach_the_papers_error_level() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "reference_weights_reach_the_papers_error_level",
        GpuContext::new(),
    ) else {
        return;
    };
    let Some(path) = mrpnn_testkit::reference_or_skip(
        "reference_weights_reach_the_papers_error_level",
        "mrpnn-official.safetensors",
    ) else {
        return;
    };
    let weights = mrpnn_nn::Weights::load(&path).unwrap();
    let mut renderer = Renderer::new(&ctx, &weights).unwrap();
    // A 64^3 procedural cloud normalised to [0, 1] at density scale 128 (the weights' range).
    let grid = procedural::cumulus(64, 2);
    assert_eq!(grid.stats().max, 1.0);
    renderer.set_volume(&ctx, &grid).unwrap();
    let mut report = Vec::new();
    for (name, sun) in [
        ("side", [1.0f32, 0.0, 0.0]),
        ("front", [0.3, 0.3, 0.9]),
        ("back", [0.3, 0.3, -0.9]),
    ] {
        let mut scene = Scene::default_scene();
        scene.volume.density_scale = 128.0;
        scene.medium.g = 0.857;
        scene.medium.albedo = [1.0; 3];
        scene.sun.direction = sun;
        scene.camera.width = 64;
        scene.camera.height = 64;
        let scene = Scene::from_toml(&scene.to_toml(), None).unwrap();
        let settings = RenderSettings::from_scene(&scene);
        let mrpnn = renderer.render(&ctx, &settings, 64, 1, |_, _| {}).unwrap();
        let single = renderer
            .render_mode(
                &ctx,
                &settings,
                64,
                1,
                NetworkMode::SingleScatterOnly,
                |_, _| {},
            )
            .unwrap();
        let reference = renderer
            .reference(
                &ctx,
                &settings,
                Sampling {
                    spp: 1024,
                    seed: 9,
                    jitter: true,
                },
                |_, _| {},
            )
            .unwrap();
        assert!(!mrpnn.has_non_finite());
        let m = compare(&mrpnn, &reference.image).unwrap();
        let s = compare(&single, &reference.image).unwrap();
        eprintln!(
            "{name} light: MRPNN tone-mapped RMSE x100 = {:.2} (mean ratio {:.3}); single scatter only = {:.2} (mean ratio {:.3})",
            m.tonemapped_rmse_x100, m.mean_ratio, s.tonemapped_rmse_x100, s.mean_ratio
        );
        report.push((name, m, s));
    }
    for (name, m, s) in &report {
        // "Far below single scattering, a few units": the authors' level is about 1-2 here.
        assert!(
            m.tonemapped_rmse_x100 < 0.4 * s.tonemapped_rmse_x100,
            "{name}: {m:?} vs {s:?}"
        );
        assert!(m.tonemapped_rmse_x100 < 5.0, "{name}: {m:?}");
    }
}
