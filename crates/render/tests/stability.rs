//! Extreme and degenerate scenes (issue 7's stability list): every image finite, work bounded
//! (caps honoured and reported), energy sane. Small images: 8 x 8 pixels.

use mrpnn_imaging::Image;
use mrpnn_nn::Weights;
use mrpnn_render::{GpuContext, Majorant, RenderSettings, Renderer, Sampling};
use mrpnn_scene::Scene;
use mrpnn_volume::{DenseGrid, procedural};

fn weights() -> Weights {
    Weights::load(&mrpnn_testkit::shipped_weights()).unwrap()
}

fn settings(f: impl FnOnce(&mut Scene)) -> RenderSettings {
    let mut scene = Scene::default_scene();
    scene.camera.width = 8;
    scene.camera.height = 8;
    f(&mut scene);
    RenderSettings::from_scene(&Scene::from_toml(&scene.to_toml(), None).unwrap())
}

fn finite(img: &Image, what: &str) {
    assert!(
        !img.has_non_finite(),
        "{what}: non-finite pixels {:?}",
        img.pixels.iter().find(|p| p.iter().any(|v| !v.is_finite()))
    );
    assert!(
        img.pixels.iter().flatten().all(|v| *v >= 0.0),
        "{what}: negative radiance"
    );
}

#[test]
fn extreme_parameters_give_finite_bounded_images() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(
        "extreme_parameters_give_finite_bounded_images",
        GpuContext::new(),
    ) else {
        return;
    };
    let mut r = Renderer::new(&ctx, &weights()).unwrap();
    let cloud = procedural::cumulus(24, 3);
    let mut huge_range = cloud.data().to_vec();
    for (i, v) in huge_range.iter_mut().enumerate() {
        *v *= if i % 7 == 0 { 1e6 } else { 1e-6 };
    }
    let huge_range = DenseGrid::new(cloud.dims(), huge_range).unwrap();
    let mut single = vec![0f32; 1];
    single[0] = 1.0;
    let grids: Vec<(&str, DenseGrid)> = vec![
        ("cloud", cloud.clone()),
        ("empty", procedural::constant([8, 8, 8], 0.0)),
        ("single voxel", DenseGrid::new([1, 1, 1], single).unwrap()),
        ("huge dynamic range", huge_range),
    ];
    type Case = (&'static str, Box<dyn Fn(&mut Scene)>);
    let cases: Vec<Case> = vec![
        ("defaults", Box::new(|_s: &mut Scene| {})),
        (
            "density 1e-4",
            Box::new(|s: &mut Scene| s.volume.density_scale = 1e-4),
        ),
        (
            "density 1e4",
            Box::new(|s: &mut Scene| s.volume.density_scale = 1e4),
        ),
        (
            "albedo 0",
            Box::new(|s: &mut Scene| s.medium.albedo = [0.0; 3]),
        ),
        (
            "albedo 0.99999",
            Box::new(|s: &mut Scene| s.medium.albedo = [0.99999; 3]),
        ),
        ("g -0.99", Box::new(|s: &mut Scene| s.medium.g = -0.99)),
        ("g 0", Box::new(|s: &mut Scene| s.medium.g = 0.0)),
        ("g 0.99", Box::new(|s: &mut Scene| s.medium.g = 0.99)),
        (
            "sun straight up",
            Box::new(|s: &mut Scene| s.sun.direction = [0.0, 1.0, 0.0]),
        ),
        (
            "sun straight down",
            Box::new(|s: &mut Scene| s.sun.direction = [0.0, -1.0, 0.0]),
        ),
        (
            "sun grazing a face",
            Box::new(|s: &mut Scene| s.sun.direction = [1.0, 0.0, 0.0]),
        ),
        (
            "camera inside",
            Box::new(|s: &mut Scene| s.camera.position = [0.05, 0.0, 0.1]),
        ),
        (
            "camera on a face, looking along it",
            Box::new(|s: &mut Scene| {
                s.camera.position = [0.5, 0.0, 2.0];
                s.camera.look_at = [0.5, 0.0, 0.0];
            }),
        ),
        (
            "sky and sun",
            Box::new(|s: &mut Scene| s.sky.radiance = [0.2, 0.4, 0.8]),
        ),
    ];
    for (gname, grid) in &grids {
        r.set_volume(&ctx, grid).unwrap();
        for (cname, f) in &cases {
            // The degenerate grids get the cases that stress them; the cloud gets every case.
            if *gname != "cloud" && !matches!(*cname, "density 1e4" | "camera inside") {
                continue;
            }
            let what = format!("{gname} / {cname}");
            let s = settings(|sc| f(sc));
            let m = r.render(&ctx, &s, 4, 1, |_, _| {}).unwrap();
            finite(&m, &format!("MRPNN {what}"));
            let pt = r
                .reference(
                    &ctx,
                    &s,
                    Sampling {
                        spp: 4,
                        seed: 1,
                        jitter: true,
                    },
                    |_, _| {},
                )
                .unwrap();
            finite(&pt.image, &format!("reference {what}"));
            assert_eq!(
                pt.stats.step_capped, 0,
                "{what}: a tracked ray hit the step cap"
            );
            eprintln!(
                "{what}: MRPNN mean {:.3e}, reference mean {:.3e}, {:.1} vertices/path, {} bounce-capped",
                m.mean()[0],
                pt.image.mean()[0],
                pt.stats.vertices as f64 / pt.stats.paths as f64,
                pt.stats.bounce_capped
            );
        }
    }
}

#[test]
fn tiny_and_oversized_images() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip("tiny_and_oversized_images", GpuContext::new())
    else {
        return;
    };
    let mut r = Renderer::new(&ctx, &weights()).unwrap();
    r.set_volume(&ctx, &procedural::cumulus(16, 1)).unwrap();
    let one = settings(|s| {
        s.camera.width = 1;
        s.camera.height = 1;
    });
    finite(&r.render(&ctx, &one, 2, 1, |_, _| {}).unwrap(), "1x1 MRPNN");
    finite(
        &r.reference(
            &ctx,
            &one,
            Sampling {
                spp: 2,
                seed: 1,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap()
        .image,
        "1x1 reference",
    );
    let wide = settings(|s| {
        s.camera.width = 4096;
        s.camera.height = 4096;
    });
    let e = r
        .render(&ctx, &wide, 1, 1, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("4096 x 4096"), "{e}");
    let strip = settings(|s| {
        s.camera.width = 4096;
        s.camera.height = 2;
    });
    finite(
        &r.reference(
            &ctx,
            &strip,
            Sampling {
                spp: 1,
                seed: 1,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap()
        .image,
        "4096x2",
    );
    let _ = Majorant::Global;
}

#[test]
fn energy_is_sane() {
    let Some(ctx) = mrpnn_testkit::gpu_or_skip("energy_is_sane", GpuContext::new()) else {
        return;
    };
    let mut r = Renderer::new(&ctx, &weights()).unwrap();
    r.set_volume(&ctx, &procedural::cumulus(24, 3)).unwrap();
    // A non-absorbing medium under a unit sky never exceeds the sky (white furnace).
    let furnace = settings(|s| {
        s.volume.density_scale = 30.0;
        s.sun.intensity = [0.0; 3];
        s.sky.radiance = [1.0; 3];
    });
    let pt = r
        .reference(
            &ctx,
            &furnace,
            Sampling {
                spp: 8,
                seed: 2,
                jitter: true,
            },
            |_, _| {},
        )
        .unwrap();
    // Environment sampling makes each path's estimate vary about the sky (its mean is exact), so
    // each pixel may exceed 1 only within 6 of its standard errors.
    for (p, v) in pt.image.pixels.iter().zip(&pt.variance_of_mean.pixels) {
        for c in 0..3 {
            assert!(
                p[c].is_finite() && p[c] <= 1.0 + 6.0 * v[c].sqrt() + 1e-5,
                "furnace exceeded its lighting: {p:?} (variance of mean {v:?})"
            );
        }
    }
    // A darker albedo never renders brighter (same seeds: the paths are the same until they
    // scatter, and every contribution carries albedo^k).
    let mut prev = f64::INFINITY;
    for a in [1.0f32, 0.8, 0.5, 0.0] {
        let s = settings(|sc| sc.medium.albedo = [a; 3]);
        let m = r.render(&ctx, &s, 4, 1, |_, _| {}).unwrap().mean()[0];
        assert!(
            m <= prev * (1.0 + 1e-6),
            "MRPNN: albedo {a} is brighter ({m} > {prev})"
        );
        prev = m;
    }
}

/// A render's queue is reused by the next one of its size: a render repeated after others (of
/// another g, of another size) must give the same image and count the same evaluations.
#[test]
fn a_render_repeated_after_others_is_the_same() {
    let test = "a_render_repeated_after_others_is_the_same";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let mut r = Renderer::new(&ctx, &weights()).unwrap();
    r.set_volume(&ctx, &procedural::cumulus(24, 3)).unwrap();
    let a = settings(|s| (s.camera.width, s.camera.height) = (16, 16));
    let other_g = settings(|s| {
        (s.camera.width, s.camera.height) = (16, 16);
        s.medium.g = 0.3;
    });
    let other_size = settings(|_| {});
    let mut run = |s: &RenderSettings| {
        let mut p = r.start_mrpnn(&ctx, s, 7).unwrap();
        r.advance_mrpnn(&ctx, &mut p, 2).unwrap();
        (p.image(&ctx).unwrap(), p.network_evaluations(&ctx).unwrap())
    };
    let (first, first_evaluations) = run(&a);
    assert!(first_evaluations > 0, "the cloud is in view");
    run(&other_g);
    run(&other_size);
    let (again, again_evaluations) = run(&a);
    assert_eq!(first_evaluations, again_evaluations);
    assert_eq!(first.pixels, again.pixels);
    finite(&again, test);
}

/// A density scale change redoes only the fields' exponentiation (their optical depths are
/// kept per light slot): the image, sun and sky slots alike, is the one a fresh renderer makes
/// at that density, bit for bit.
#[test]
fn a_density_change_gives_a_fresh_renderers_image() {
    let test = "a_density_change_gives_a_fresh_renderers_image";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let grid = procedural::cumulus(24, 3);
    let at = |density: f32| {
        let mut s = settings(|s| (s.camera.width, s.camera.height) = (16, 16));
        s.density_scale = density;
        s.sky = mrpnn_render::Sky::constant([0.4, 0.6, 0.9]);
        s.sky_directions = 4;
        s
    };
    let run = |r: &mut Renderer, s: &RenderSettings| {
        let mut p = r.start_mrpnn(&ctx, s, 7).unwrap();
        r.advance_mrpnn(&ctx, &mut p, 2).unwrap();
        p.image(&ctx).unwrap()
    };
    let mut changed = Renderer::new(&ctx, &weights()).unwrap();
    changed.set_volume(&ctx, &grid).unwrap();
    let before = run(&mut changed, &at(40.0));
    let after = run(&mut changed, &at(90.0));
    let mut fresh = Renderer::new(&ctx, &weights()).unwrap();
    fresh.set_volume(&ctx, &grid).unwrap();
    let expected = run(&mut fresh, &at(90.0));
    assert_ne!(before.pixels, after.pixels, "the density change shows");
    assert_eq!(after.pixels, expected.pixels);
    finite(&after, test);
}
