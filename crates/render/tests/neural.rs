//! The fused MRPNN kernel against its CPU twins: the network (random weights, and the authors'
//! weights on the reference vectors) and the descriptor.

use mrpnn_nn::{Descriptor, Network, Stencil, Weights};
use mrpnn_render::mrpnn::descriptor_twin as descriptor;
use mrpnn_render::mrpnn::network::shape::Shape;
use mrpnn_render::{
    CollisionRay, FeatureInputs, GpuContext, GpuScene, KernelOptions, LabelWalker, Lookups,
    NetworkMode, NetworkPass, NetworkWeights, NeuralKernel, PointQuery, Precision, Products,
    RenderSettings, Renderer,
};
use mrpnn_scene::Scene;
use mrpnn_volume::procedural;

use mrpnn_testkit::Lcg as Rng;

fn orthogonal(omega: [f32; 3], r: [f32; 3]) -> [f32; 3] {
    let d = omega[0] * r[0] + omega[1] * r[1] + omega[2] * r[2];
    let v = [
        r[0] - d * omega[0],
        r[1] - d * omega[1],
        r[2] - d * omega[2],
    ];
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

fn max_relative(gpu: &[f32], cpu: &[f32], floor: f32) -> f32 {
    gpu.iter()
        .zip(cpu)
        .map(|(a, b)| (a - b).abs() / b.abs().max(floor))
        .fold(0.0, f32::max)
}

#[test]
fn gpu_network_matches_cpu_on_random_weights_and_descriptors() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "gpu_network_matches_cpu_on_random_weights_and_descriptors",
        GpuContext::new(),
    ) else {
        return;
    };
    let mut rng = Rng(3);
    let mut inputs: Vec<(Descriptor, f32)> = Vec::new();
    for _ in 0..96 {
        let mut stream = || (0..192).map(|_| rng.uniform()).collect::<Vec<f32>>();
        let (density, transmittance, phase) = (stream(), stream(), stream());
        let d = Descriptor {
            density,
            transmittance,
            phase,
            g: rng.uniform() * 0.9,
            gamma: rng.uniform() * 3.1,
        };
        inputs.push((d, rng.uniform()));
    }
    // Most random ReLU networks output 0 everywhere; take the first seed whose output is not
    // (deterministic: the same seed every run).
    let (weights, net, cpu) = (1..200)
        .map(|seed| {
            let w = Weights::random(seed, 0.25);
            let net = Network::new(w.clone());
            let cpu: Vec<f32> = inputs
                .iter()
                .map(|(d, a)| net.s_ms(d, [*a; 3])[0])
                .collect();
            (w, net, cpu)
        })
        .find(|(_, _, cpu)| cpu.iter().filter(|v| **v > 1e-3).count() > 48)
        .expect("some seed gives a network with signal");
    drop(net);
    let gpu = NetworkPass::new(&ctx)
        .unwrap()
        .evaluate(&ctx, &NetworkWeights::upload(&ctx, &weights), &inputs)
        .unwrap();
    let worst = max_relative(&gpu, &cpu, 1e-3);
    eprintln!(
        "random weights: max relative |GPU - CPU| network difference over 96 descriptors = {worst:e}"
    );
    assert!(worst <= 1e-4, "{worst}");
    let test = "gpu_network_matches_cpu_on_random_weights_and_descriptors (f16)";
    if !ctx.device.features().contains(wgpu::Features::SHADER_F16) {
        mrpnn_testkit::skip(test, "the adapter has no SHADER_F16", "MRPNN_REQUIRE_GPU");
        return;
    }
    // The device's shape in f16 and the plain one (weights in storage buffers).
    let device = Shape::for_device(&ctx.adapter_info, ctx.device.features()).with_half(true);
    let plain = Shape::PLAIN.with_half(true);
    for shape in if device == plain {
        vec![plain]
    } else {
        vec![device, plain]
    } {
        let gpu = NetworkPass::with_shape(&ctx, shape)
            .unwrap()
            .evaluate(
                &ctx,
                &NetworkWeights::upload_for(&ctx, &weights, shape),
                &inputs,
            )
            .unwrap();
        let (worst, mean) = relative_errors(&gpu, &cpu, 1e-2);
        eprintln!(
            "random weights, {}: relative |GPU - CPU| over 96 descriptors: max {worst:e}, mean {mean:e}",
            shape.module()
        );
        // f16 keeps 11 significant bits (a relative step of 4.9e-4 per rounding); through the
        // network's ~30 layers, with sums of up to 144 products per row accumulated in f16,
        // lavapipe measures a max of 2.5e-3 and a mean of 6.2e-4 (IEEE f16 there as on GPUs);
        // the bounds leave 6x.
        assert!(worst <= 2e-2 && mean <= 4e-3, "max {worst}, mean {mean}");
    }
}

/// Max and mean of |gpu - cpu| / max(|cpu|, floor).
fn relative_errors(gpu: &[f32], cpu: &[f32], floor: f32) -> (f32, f32) {
    let e: Vec<f32> = gpu
        .iter()
        .zip(cpu)
        .map(|(a, b)| (a - b).abs() / b.abs().max(floor))
        .collect();
    (
        e.iter().copied().fold(0.0, f32::max),
        e.iter().sum::<f32>() / e.len() as f32,
    )
}

#[test]
fn gpu_network_reproduces_the_reference_vectors() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "gpu_network_reproduces_the_reference_vectors",
        GpuContext::new(),
    ) else {
        return;
    };
    let test = "gpu_network_reproduces_the_reference_vectors";
    let (Some(wp), Some(vp)) = (
        mrpnn_testkit::reference_or_skip(test, "mrpnn-official.safetensors"),
        mrpnn_testkit::reference_or_skip(test, "network-vectors.json"),
    ) else {
        return;
    };
    let reference = Weights::load(&wp).unwrap();
    let weights = NetworkWeights::upload(&ctx, &reference);
    let (mut inputs, mut want) = (Vec::new(), Vec::new());
    for v in mrpnn_nn::reference_vectors(&std::fs::read_to_string(vp).unwrap()).unwrap() {
        inputs.push((v.descriptor, v.albedo));
        want.push(v.s_ms as f32);
    }
    let gpu = NetworkPass::new(&ctx)
        .unwrap()
        .evaluate(&ctx, &weights, &inputs)
        .unwrap();
    let worst = max_relative(&gpu, &want, 1e-2);
    eprintln!("reference weights: max relative |GPU - reference| over 48 vectors = {worst:e}");
    assert!(worst <= 1e-4, "{worst}");
    if !ctx.has_f16() {
        let why = "the adapter has no SHADER_F16 (f16 part)";
        return mrpnn_testkit::skip(test, why, "MRPNN_REQUIRE_GPU");
    }
    let shape = Shape::for_device(&ctx.adapter_info, ctx.device.features()).with_half(true);
    let gpu = NetworkPass::with_shape(&ctx, shape)
        .unwrap()
        .evaluate(
            &ctx,
            &NetworkWeights::upload_for(&ctx, &reference, shape),
            &inputs,
        )
        .unwrap();
    let (worst, mean) = relative_errors(&gpu, &want, 1e-2);
    eprintln!(
        "reference weights, {}: relative |GPU - reference| over 48 vectors: max {worst:e}, mean {mean:e}",
        shape.module()
    );
    // The bounds of the random-weights test (see there); lavapipe measures a max of 8.0e-3 and
    // a mean of 1.3e-3 here.
    assert!(worst <= 2e-2 && mean <= 4e-3, "max {worst}, mean {mean}");
}

#[test]
fn gpu_descriptor_and_output_match_the_cpu_twins() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "gpu_descriptor_and_output_match_the_cpu_twins",
        GpuContext::new(),
    ) else {
        return;
    };
    let grid = procedural::cumulus(32, 6);
    let mut features = GpuScene::new(&ctx, &grid).unwrap();
    let mut scene = Scene::default_scene();
    scene.sun.direction = [1.0, 0.3, 0.2];
    scene.medium.albedo = [1.0, 0.8, 0.8];
    let scene = Scene::from_toml(&scene.to_toml(), None).unwrap();
    let settings = RenderSettings::from_scene(&scene);
    let light = settings.sun_direction;
    features
        .prepare(
            &ctx,
            FeatureInputs {
                light,
                density_scale: settings.density_scale,
                g: settings.g,
            },
            Products::Mrpnn,
        )
        .unwrap();
    let data = features.read_features(&ctx).unwrap();
    let weights = Weights::random(11, 0.2);
    let net = Network::new(weights.clone());

    // Points inside the cloud, at its edge, and near a cube face (stencil partly outside).
    let mut rng = Rng(17);
    let mut queries = Vec::new();
    for k in 0..24 {
        let u = if k < 20 {
            [
                rng.uniform() * 0.5 - 0.25,
                rng.uniform() * 0.4 - 0.1,
                rng.uniform() * 0.5 - 0.25,
            ]
        } else {
            [0.49, rng.uniform() - 0.5, -0.45]
        };
        let omega = rng.unit();
        queries.push(PointQuery::new(u, omega, orthogonal(omega, rng.unit())));
    }
    let stencil = Stencil::mrpnn();
    let inputs = FeatureInputs {
        light,
        density_scale: settings.density_scale,
        g: settings.g,
    };
    let wants: Vec<Descriptor> = queries
        .iter()
        .map(|q| descriptor::descriptor(&data, &stencil, &inputs, q.u, q.omega, q.y_axis))
        .collect();
    // Worst |GPU - CPU| / max(1, |CPU|) over the features, and worst S_ms relative error.
    let compare = |lookups: Lookups| {
        let kernel = NeuralKernel::with_options(
            &ctx,
            KernelOptions {
                lookups,
                precision: Precision::F32,
            },
        )
        .unwrap();
        let gpu_weights = kernel.upload_weights(&ctx, &weights);
        let results = kernel
            .evaluate_points(&ctx, &features, &gpu_weights, &settings, &queries)
            .unwrap();
        let (mut worst_d, mut worst_s) = (0f32, 0f32);
        for (r, want) in results.iter().zip(&wants) {
            for (a, b) in [
                (&r.descriptor.density, &want.density),
                (&r.descriptor.transmittance, &want.transmittance),
                (&r.descriptor.phase, &want.phase),
            ] {
                for (x, y) in a.iter().zip(b.iter()) {
                    worst_d = worst_d.max((x - y).abs() / y.abs().max(1.0));
                }
            }
            let s = net.s_ms(want, settings.albedo);
            worst_s = worst_s.max(max_relative(&r.s_ms, &s, 1e-3));
        }
        eprintln!(
            "{lookups} lookups: max |GPU - CPU| / max(1, |CPU|) over 24 points x 576 features = {worst_d:e}; S_ms max relative = {worst_s:e}"
        );
        let dens: f32 = results
            .iter()
            .map(|r| r.descriptor.density.iter().sum::<f32>())
            .sum();
        assert!(dens > 1.0, "the points must see the cloud");
        (worst_d, worst_s)
    };
    let (worst_d, worst_s) = compare(Lookups::Exact);
    assert!(worst_d <= 1e-5, "{worst_d}");
    assert!(worst_s <= 1e-4, "{worst_s}");
    // The sampler's interpolation weights have the texture unit's precision (Vulkan guarantees
    // 4 sub-texel bits, lavapipe and most GPUs have 8: a weight off by up to 2^-9), so the
    // filtered features may differ by a few thousandths of a neighbouring texels' difference.
    if ctx
        .device
        .features()
        .contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER)
    {
        let (worst_d, worst_s) = compare(Lookups::Filtered);
        // Where the probe finds the filtering exact (lavapipe), the filtered features are the
        // exact ones to rounding, which is what lets `Lookups::Auto` pick them there.
        let exact = mrpnn_render::shared::filter_probe::filtering_is_exact(&ctx).unwrap();
        let (bound_d, bound_s) = if exact { (1e-5, 1e-4) } else { (2e-2, 2e-2) };
        assert!(worst_d <= bound_d, "{worst_d} (filtering exact: {exact})");
        assert!(worst_s <= bound_s, "{worst_s} (filtering exact: {exact})");
        if ctx.adapter_info.device_type == wgpu::DeviceType::Cpu {
            assert!(exact, "lavapipe filters in f32; the probe must say so");
        }
    } else {
        mrpnn_testkit::skip(
            "gpu_descriptor_and_output_match_the_cpu_twins (filtered part)",
            "the adapter has no ADDRESS_MODE_CLAMP_TO_BORDER",
            "MRPNN_REQUIRE_GPU",
        );
    }
}

/// The render kernel's network term, at its own collisions, against point mode at collisions
/// along the same pixels' rays, per 8 x 8 tile (one workgroup), on a back-lit cloud whose
/// silhouette puts sky and cloud pixels in the same workgroups. Lavapipe once read zeros for
/// the coarse-mip features there, making the term up to 1000x too large in dim pixels.
#[test]
fn render_kernel_network_term_matches_point_mode_next_to_the_sky() {
    let test = "render_kernel_network_term_matches_point_mode_next_to_the_sky";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let grid = procedural::cumulus(48, 6);
    let mut scene = Scene::default_scene();
    scene.sun.direction = [0.3, 0.3, -0.9];
    scene.medium.g = 0.857;
    scene.medium.albedo = [1.0; 3];
    scene.camera.width = 32;
    scene.camera.height = 32;
    let scene = Scene::from_toml(&scene.to_toml(), None).unwrap();
    let s = RenderSettings::from_scene(&scene);
    let weights = Weights::load(&mrpnn_nn::resolve_weights_path(None).unwrap()).unwrap();
    let mut renderer = Renderer::new(&ctx, &weights).unwrap();
    renderer.set_volume(&ctx, &grid).unwrap();
    let n = s.width as usize;
    let frames = 16u32;
    // Renders with and without the network from the same seed share every random number, so
    // their difference is exactly the network's term at that frame's collision.
    let mut render_samples = vec![Vec::new(); n * n];
    for seed in 0..frames {
        let mut one = |mode| {
            renderer
                .render_mode(&ctx, &s, 1, 100 + seed, mode, |_, _| {})
                .unwrap()
                .pixels
        };
        let (on, off) = (
            one(NetworkMode::Enabled),
            one(NetworkMode::SingleScatterOnly),
        );
        for (i, (a, b)) in on.iter().zip(&off).enumerate() {
            render_samples[i].push((a[0] - b[0]) / (s.sun_intensity[0] * s.albedo[0]));
        }
    }
    // Point mode: as many jittered rays per pixel, their first collisions, a random roll.
    let volume = GpuScene::new(&ctx, &grid).unwrap();
    let walker = LabelWalker::new(&ctx).unwrap();
    let mut rng = Rng(5);
    let mut rays = Vec::new();
    for i in 0..n * n {
        for k in 0..frames {
            let (x, y) = (
                (i % n) as f32 + rng.uniform(),
                (i / n) as f32 + rng.uniform(),
            );
            rays.push(CollisionRay {
                origin: s.camera.origin,
                id: i as u32 * frames + k,
                direction: s.camera.ray(s.width, s.height, x, y),
                _pad: 0,
            });
        }
    }
    let hits = walker
        .first_collisions(&ctx, &volume, s.density_scale, &rays, 3)
        .unwrap();
    let mut queries = Vec::new();
    let mut query_ray = Vec::new();
    for (r, t) in rays.iter().zip(&hits) {
        if let Some(t) = t {
            let u = [0, 1, 2].map(|a| r.origin[a] + t * r.direction[a]);
            queries.push(PointQuery::new(
                u,
                r.direction,
                orthogonal(r.direction, rng.unit()),
            ));
            query_ray.push(r.id as usize);
        }
    }
    let mut point_samples = vec![vec![0.0f32; frames as usize]; n * n];
    let results = renderer.evaluate_points(&ctx, &s, &queries).unwrap();
    for (r, id) in results.iter().zip(&query_ray) {
        point_samples[id / frames as usize][id % frames as usize] = r.s_ms[0];
    }
    let mean_se = |v: &[f32]| {
        let m = v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|&x| (x as f64 - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, (var / v.len() as f64).sqrt())
    };
    let (mut tiles, mut worst) = (0, 0.0f64);
    for ty in 0..n / 8 {
        for tx in 0..n / 8 {
            let pixels: Vec<usize> = (0..64)
                .map(|k| (ty * 8 + k / 8) * n + tx * 8 + k % 8)
                .collect();
            let hit_pixels = pixels
                .iter()
                .filter(|&&p| point_samples[p].iter().any(|&x| x > 0.0))
                .count();
            if hit_pixels == 0 || hit_pixels == 64 {
                continue; // all sky or all cloud: not what this test is about
            }
            let gather = |samples: &[Vec<f32>]| -> Vec<f32> {
                pixels
                    .iter()
                    .flat_map(|&p| samples[p].iter().copied())
                    .collect()
            };
            let (mr, sr) = mean_se(&gather(&render_samples));
            let (mp, sp) = mean_se(&gather(&point_samples));
            // 4 standard errors of the difference (1024 samples a side: the CLT holds, and a
            // false failure over the tiles is below 1e-3), plus 2% for the pixel-footprint
            // jitter being drawn differently on the two sides.
            let z = (mr - mp).abs() / (4.0 * (sr * sr + sp * sp).sqrt() + 0.02 * mr.max(mp));
            eprintln!(
                "tile ({tx}, {ty}): {hit_pixels} cloud pixels, render {mr:.3e} +- {sr:.1e}, point mode {mp:.3e} +- {sp:.1e}"
            );
            tiles += 1;
            worst = worst.max(z);
        }
    }
    eprintln!("{tiles} mixed sky/cloud tiles; worst |render - point| / tolerance = {worst:.2}");
    assert!(tiles >= 4, "only {tiles} tiles mix sky and cloud");
    assert!(
        worst <= 1.0,
        "the render kernel's network term disagrees with point mode: {worst:.2}"
    );
}
