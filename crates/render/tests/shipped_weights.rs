//! The shipped network against labels at the default scene's own collision points: the
//! default cloud (`cumulus-1`) is a test volume, never trained on, so this checks that the
//! network generalises where the README's first command renders, point by point, before any
//! image error hides why.
//!
//! Points: first collisions of a grid of the default camera's rays (the points the render
//! kernel evaluates the network at). Labels: 128 albedo-1 walks each (algorithm.md section 7; per-label
//! relative standard error ~30%, so the mean over the ~60-80 lit points is known to ~4%). The
//! network runs in point mode (the render kernel's own descriptor and network code).
//! Tolerances are the network's, not the noise's: its mean prediction within [0.8, 1.25] of
//! the mean label (the authors' network gives 1.06 here), and at most 10% of the points with a
//! clear label (> 0.05) predicted at under a tenth of it. The weights shipped on 2026-12-14
//! failed both (0.40 over 111 points; exact zeros at most shadowed points, a dead output
//! ReLU); the stage-5 weights of 2026-12-16 gave 0.49 (an underfit near albedo 1 at high g);
//! those of that evening (one long run with a decaying rate) gave 0.77; the fine-tune of
//! 2026-12-17 (high-order points drawn 48 more times per pass, FG) gave 0.84, 1 of 72 missed,
//! against labels from the walker before 2026-12-21, which were dark in dense media like these
//! (density 128), and 0.800 against the fixed walker's (authors' 1.062); DW80, trained on the
//! fixed labels and shipped on 2026-12-25, gives 0.927, none missed.

use glam::Vec3;
use mrpnn_nn::Weights;
use mrpnn_render::{
    CollisionRay, GpuContext, GpuScene, LabelWalker, NeuralKernel, PointQuery, Products,
    RenderSettings, WalkQuery, WalkSettings,
};
use mrpnn_scene::Scene;

#[test]
fn shipped_weights_predict_the_labels_at_the_default_scenes_collisions() {
    let test = "shipped_weights_predict_the_labels_at_the_default_scenes_collisions";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let scene = Scene::default_scene();
    let grid = mrpnn_volume::load_source(&scene.volume.path).unwrap();
    let s = RenderSettings::from_scene(&scene);
    let mut volume = GpuScene::new(&ctx, &grid).unwrap();
    volume.prepare(&ctx, &s, Products::Mrpnn).unwrap();
    let walker = LabelWalker::new(&ctx).unwrap();
    let n = 24u32;
    let rays: Vec<CollisionRay> = (0..n * n)
        .map(|i| CollisionRay {
            origin: s.camera.origin,
            id: i,
            direction: s
                .camera
                .ray(n, n, (i % n) as f32 + 0.5, (i / n) as f32 + 0.5),
            _pad: 0,
        })
        .collect();
    let hits = walker
        .first_collisions(&ctx, &volume, s.density_scale, &rays, 3)
        .unwrap();
    let (mut points, mut queries) = (Vec::new(), Vec::new());
    for (r, t) in rays.iter().zip(&hits) {
        let Some(t) = t else { continue };
        let u = [0, 1, 2].map(|a| r.origin[a] + t * r.direction[a]);
        let w = r.direction;
        // Any unit vector orthogonal to omega will do as the stencil roll; vary it per ray.
        let phi = r.id as f32 * 2.4;
        let y_axis = Vec3::from(w)
            .cross(Vec3::new(phi.cos(), phi.sin(), 0.5))
            .normalize();
        points.push(PointQuery::new(u, w, y_axis.to_array()));
        queries.push(WalkQuery {
            u,
            g: s.g,
            omega: w,
            id: r.id,
        });
    }
    assert!(
        points.len() >= 40,
        "only {} rays hit the cloud",
        points.len()
    );
    let walk = WalkSettings {
        sun_direction: s.sun_direction,
        density_scale: s.density_scale,
        walks: 128,
        max_orders: 512,
        walk_albedo: 1.0,
        seed: 9,
    };
    let mut labels = Vec::new();
    for chunk in queries.chunks(64) {
        labels.extend(walker.walk(&ctx, &volume, &walk, chunk).unwrap().0);
    }
    let albedo = s.albedo[0];
    let label: Vec<f32> = labels.iter().map(|l| l.s_ms(albedo)).collect();
    let mean_label = label.iter().sum::<f32>() / label.len() as f32;

    let kernel = NeuralKernel::new(&ctx).unwrap();
    let predict = |weights: &Weights| -> Vec<f32> {
        kernel
            .evaluate_points(
                &ctx,
                &volume,
                &kernel.upload_weights(&ctx, weights),
                &s,
                &points,
            )
            .unwrap()
            .iter()
            .map(|r| r.s_ms[0])
            .collect()
    };
    let summary = |pred: &[f32]| {
        let ratio = pred.iter().sum::<f32>() / pred.len() as f32 / mean_label;
        let clear: Vec<usize> = (0..label.len()).filter(|&i| label[i] > 0.05).collect();
        let missed =
            clear.iter().filter(|&&i| pred[i] < 0.1 * label[i]).count() as f32 / clear.len() as f32;
        (ratio, missed, clear.len())
    };
    // The authors' weights, for comparison only (the test does not depend on them).
    let authors =
        mrpnn_testkit::repository().join("../shared/reference/mrpnn-official.safetensors");
    if authors.exists() {
        let (ratio, missed, _) = summary(&predict(&Weights::load(&authors).unwrap()));
        eprintln!("authors' weights: mean prediction / label {ratio:.3}, missed {missed:.3}");
    }
    let shipped = mrpnn_testkit::shipped_weights();
    assert!(shipped.ends_with(mrpnn_nn::SHIPPED_WEIGHTS));
    let (ratio, missed, clear) = summary(&predict(&Weights::load(&shipped).unwrap()));
    eprintln!(
        "shipped weights, {} points (mean label {mean_label:.4}, {clear} above 0.05): mean \
         prediction / label {ratio:.3}, missed {missed:.3}",
        points.len()
    );
    // Bounds of 0.8-1.25: 0.75 from 2026-12-21, while FG (trained on labels 11% dark at this
    // density; training/EXPERIMENTS.md, first section) was shipped and read 0.800 here, a
    // margin below the labels' own noise; DW80, trained on the remade labels, reads 0.927.
    assert!(
        (0.8..=1.25).contains(&ratio),
        "mean prediction / mean label = {ratio}"
    );
    assert!(
        missed <= 0.1,
        "{missed} of the clearly lit points predicted ~0"
    );
}
