//! The whole pipeline on a tiny data set: gen-data (deterministic, resumable, shardable) ->
//! the Python trainer (a few steps) -> export -> the Rust loader, the plain-Rust forward pass
//! and the GPU kernel reproduce the trainer's outputs on the same descriptors.
//!
//! Needs a Vulkan adapter (lavapipe) and the trainer's environment (`training/.venv`, or the
//! interpreter named by MRPNN_PYTHON). Without them the test says SKIPPED and why, unless
//! MRPNN_REQUIRE_GPU=1 / MRPNN_REQUIRE_TRAINER=1 (set by `.ci/run`) make that a failure.

use mrpnn_datagen::{
    DatasetConfig, Generator, Unit, config_fingerprint, unit_done, units, write_manifest,
    write_shard,
};
use mrpnn_nn::{DESCRIPTOR_WIDTH, Descriptor, FEATURES, Network, POINTS, Weights, decode};
use mrpnn_render::{GpuContext, NetworkPass, NetworkWeights};
use mrpnn_testkit::{f32_tensor as tensor, repository as repo_root};
use std::path::{Path, PathBuf};

fn python_or_skip(test: &str) -> Option<PathBuf> {
    let p = std::env::var_os("MRPNN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("training/.venv/bin/python"));
    if p.exists() {
        return Some(p);
    }
    let why = format!(
        "{} not found (install: python3 -m venv training/.venv && training/.venv/bin/pip \
         install -r training/requirements.txt)",
        p.display()
    );
    mrpnn_testkit::skip(test, &why, "MRPNN_REQUIRE_TRAINER");
    None
}

/// Runs `python -m module args` in `training/`; its stdout and stderr, after asserting success.
fn run_module(python: &Path, module: &str, args: &[&str]) -> String {
    let out = std::process::Command::new(python)
        .current_dir(repo_root().join("training"))
        .args(["-m", module])
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("run {module}: {e}"));
    let log =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{module} failed:\n{log}");
    log
}

/// The line of `mrpnn_train.views`' output for the cumulus-104 view that contains `marker`,
/// and the numbers after its last colon.
fn view_row<'a>(views: &'a str, marker: &str) -> (&'a str, Vec<f64>) {
    let line = views
        .lines()
        .find(|l| l.contains("cumulus-104") && l.contains(marker))
        .unwrap_or_else(|| panic!("no view row with {marker}: {views}"));
    let numbers = line
        .rsplit(':')
        .next()
        .unwrap()
        .split(|c: char| c == ',' || c == '(' || c == ')' || c.is_whitespace())
        .filter_map(|w| w.parse().ok())
        .collect();
    (line, numbers)
}

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temporary path")
}

fn tiny_config() -> DatasetConfig {
    DatasetConfig {
        resolution: 24,
        groups_per_volume: 1,
        g_per_group: 2,
        points_per_g: 48,
        walks: 32,
        max_orders: 64,
        seed: 3,
        volumes: vec!["cumulus-101".into(), "cumulus-104".into()],
        ..DatasetConfig::default()
    }
}

/// A stored descriptor: the stencil features, then g and gamma.
fn descriptor(v: &[f32]) -> Descriptor {
    Descriptor {
        density: v[..POINTS].to_vec(),
        transmittance: v[POINTS..2 * POINTS].to_vec(),
        phase: v[2 * POINTS..FEATURES].to_vec(),
        g: v[FEATURES],
        gamma: v[FEATURES + 1],
    }
}

#[test]
fn shards_are_disjoint_and_cover_every_unit() {
    let mut c = tiny_config();
    c.groups_per_volume = 5;
    let all = units(&c, (0, 1));
    let mut joined: Vec<Unit> = (0..3).flat_map(|k| units(&c, (k, 3))).collect();
    joined.sort_by_key(|u| (u.volume, u.group));
    assert_eq!(joined, all);
    assert_eq!(all.len(), 10);
}

#[test]
fn g_step_is_validated_and_absent_from_old_fingerprints() {
    let mut c = tiny_config();
    assert!(
        !config_fingerprint(&c).contains("g_step"),
        "v1-v11 manifests stay valid"
    );
    c.ranges.g_step = 0.25;
    c.validate().unwrap();
    assert!(config_fingerprint(&c).contains("\"g_step\":0.25"));
    for bad in [-0.1, 0.6, f32::NAN] {
        c.ranges.g_step = bad;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("g step"), "{bad}: {e}");
    }
}

#[test]
fn target_half_width_is_validated_and_absent_from_old_fingerprints() {
    let mut c = tiny_config();
    assert_eq!(c.ranges.target_half_width, mrpnn_datagen::CENTRAL_TARGET);
    assert!(
        !config_fingerprint(&c).contains("target_half_width"),
        "v1-v21 manifests stay valid"
    );
    c.ranges.target_half_width = 0.5;
    c.validate().unwrap();
    assert!(config_fingerprint(&c).contains("\"target_half_width\":0.5"));
    for bad in [0.0, -0.1, 0.6, f32::NAN] {
        c.ranges.target_half_width = bad;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("ray target half-width"), "{bad}: {e}");
    }
}

#[test]
fn uniform_eye_sun_angle_is_absent_from_old_fingerprints() {
    let mut c = tiny_config();
    assert!(
        !config_fingerprint(&c).contains("uniform_eye_sun_angle"),
        "v1-v22 manifests stay valid"
    );
    c.ranges.uniform_eye_sun_angle = true;
    c.validate().unwrap();
    assert!(config_fingerprint(&c).contains("\"uniform_eye_sun_angle\":true"));
}

#[test]
fn path_vertices_are_validated_and_absent_from_old_fingerprints() {
    let mut c = tiny_config();
    assert_eq!(c.ranges.path_vertices, 1);
    assert!(
        !config_fingerprint(&c).contains("path_vertices"),
        "v1-v26 manifests stay valid"
    );
    c.ranges.path_vertices = 4;
    c.validate().unwrap();
    assert!(config_fingerprint(&c).contains("\"path_vertices\":4"));
    for bad in [0, mrpnn_datagen::MAX_PATH_VERTICES + 1] {
        c.ranges.path_vertices = bad;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("path vertices"), "{bad}: {e}");
    }
}

/// Walks on from the first collisions put points deeper inside the medium: on the sphere
/// (radius 0.35) at density scale 16 (a mean free path of 1/16 where the density is 1), the
/// first collisions lie near its skin, and walks of four vertices take a share of the points
/// a free path or more further in.
#[test]
fn path_vertices_put_points_deeper_inside_the_medium() {
    let test = "path_vertices_put_points_deeper_inside_the_medium";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let mut config = tiny_config();
    config.volumes = vec!["sphere".into()];
    config.groups_per_volume = 2;
    config.points_per_g = 64;
    config.walks = 4;
    config.max_orders = 8;
    config.ranges.density_scale = [16.0, 16.0];
    // Mean depth below the sphere's skin (0.35 - |u|) of every unit's points, and how many
    // lie at later vertices.
    let depth = |config: &DatasetConfig| {
        let mut generator = Generator::new(&ctx).unwrap();
        let (mut depths, mut later) = (Vec::new(), 0);
        for u in units(config, (0, 1)) {
            let (bytes, report) = generator.run_unit(&ctx, config, u, |_| {}).unwrap();
            assert_eq!(report.points, 2 * 64, "every g's points are found");
            later += report.later_vertices;
            let (_, query) = tensor(&bytes, "query");
            depths.extend(
                query
                    .chunks(7)
                    .map(|q| 0.35 - (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt()),
            );
        }
        assert!(
            depths.iter().all(|d| *d > -0.06),
            "every point lies in the sphere or its soft edge (0.04 wide): {depths:?}"
        );
        (depths.iter().sum::<f32>() / depths.len() as f32, later)
    };
    let (first, none) = depth(&config);
    assert_eq!(
        none, 0,
        "without path vertices every point is a first collision"
    );
    config.ranges.path_vertices = 4;
    let (walked, later) = depth(&config);
    // Measured (lavapipe): 97 of the 256 points.
    assert!(
        (32..256).contains(&later),
        "{later} of 256 points at later vertices"
    );
    // Measured (lavapipe): 0.033 for first collisions, 0.056 with four vertices.
    assert!(
        walked > 1.3 * first,
        "mean depth: first collisions {first:.4}, four vertices {walked:.4}"
    );
}

/// With a g step the generator builds each g's phase LUT once and reuses it across groups and
/// volumes; the shards are bit-identical to those of generators that build every LUT.
#[test]
fn reused_phase_luts_leave_shards_unchanged() {
    let test = "reused_phase_luts_leave_shards_unchanged";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let mut config = tiny_config();
    config.volumes.truncate(1);
    config.groups_per_volume = 2;
    config.g_per_group = 2;
    config.points_per_g = 16;
    config.walks = 8;
    // g in [0, 0.95] on a 0.5 grid: 0, 0.5 or (clamped) 0.95.
    config.ranges.g = [0.0, 0.95];
    config.ranges.g_positive = 1.0;
    config.ranges.g_step = 0.5;
    config.validate().unwrap();
    let all = units(&config, (0, 1));
    let mut reusing = Generator::new(&ctx).unwrap();
    let mut gs = Vec::new();
    for u in &all {
        let (bytes, _) = reusing.run_unit(&ctx, &config, *u, |_| {}).unwrap();
        let (fresh, _) = Generator::new(&ctx)
            .unwrap()
            .run_unit(&ctx, &config, *u, |_| {})
            .unwrap();
        for name in ["descriptor", "orders", "label_mean", "query"] {
            assert!(
                tensor(&bytes, name) == tensor(&fresh, name),
                "unit {u:?}: {name} differs with reused LUTs"
            );
        }
        let (_, query) = tensor(&bytes, "query");
        gs.extend(query.chunks(7).map(|q| q[6]));
    }
    assert!(
        gs.iter().all(|g| [0.0, 0.5, 0.95].contains(g)),
        "g on the 0.5 grid: {gs:?}"
    );
    let mut distinct: Vec<u32> = gs.iter().map(|g| g.to_bits()).collect();
    distinct.sort_unstable();
    distinct.dedup();
    // 4 draws onto at most 3 values: some LUT was reused, and one is held per value.
    assert_eq!(reusing.phase_luts_held(), distinct.len());
    assert!(distinct.len() < all.len() * config.g_per_group as usize);
}

#[test]
fn gen_data_train_export_and_parity() {
    let test = "gen_data_train_export_and_parity";
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, GpuContext::new()) else {
        return;
    };
    let Some(python) = python_or_skip(test) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("mrpnn-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = tiny_config();
    config.validate().unwrap();
    let mut generator = Generator::new(&ctx).unwrap();
    let all = units(&config, (0, 1));
    let mut first = None;
    for u in &all {
        assert!(!unit_done(&dir, &config, *u).unwrap());
        let (bytes, report) = generator.run_unit(&ctx, &config, *u, |_| {}).unwrap();
        assert_eq!(report.points, 96);
        assert_eq!(report.stats.step_capped, 0);
        write_shard(&dir, &u.file_name(&config), &bytes).unwrap();
        first.get_or_insert(bytes);
    }
    // Resuming finds every unit done; a unit made again is bit-identical (deterministic).
    for u in &all {
        assert!(unit_done(&dir, &config, *u).unwrap());
    }
    let (again, _) = generator.run_unit(&ctx, &config, all[0], |_| {}).unwrap();
    for name in [
        "descriptor",
        "orders",
        "label_mean",
        "label_std_error",
        "query",
    ] {
        assert!(
            tensor(&again, name) == tensor(first.as_ref().unwrap(), name),
            "unit 0's {name} differs when made again"
        );
    }
    let manifest = write_manifest(&dir, &config).unwrap();
    assert_eq!(manifest.points, 192);
    // Settings that differ from the shards' are refused, not mixed.
    let mut other = config.clone();
    other.walks = 64;
    assert!(write_manifest(&dir, &other).is_err());
    let (shape, labels) = tensor(first.as_ref().unwrap(), "label_mean");
    assert_eq!(shape, vec![96]);
    assert!(labels.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(labels.iter().any(|v| *v > 0.0));

    let weights = dir.join("weights.safetensors");
    let parity = dir.join("parity.safetensors");
    let log = run_module(
        &python,
        "mrpnn_train.train",
        &[
            "--data",
            path(&dir),
            "--out",
            path(&weights),
            "--parity",
            path(&parity),
            "--steps",
            "24",
            "--val-every",
            "8",
            "--batch",
            "16",
            "--decay-start",
            "0.5",
            "--high-g-draws",
            "1",
            "--high-order-draws",
            "1",
            "--steepest-draws",
            "1",
            "--dense-draws",
            "1",
            "--steep-albedo-max",
            "0.9",
            "--checkpoint-every",
            "8",
        ],
    );
    assert!(log.contains("parameters: 49,673"), "{log}");
    // --checkpoint-every 8: steps 8, 16 and 24 beside the export, each a loadable network.
    for step in [8, 16, 24] {
        let checkpoint = dir.join(format!("weights-step{step}.safetensors"));
        Weights::load(&checkpoint).unwrap_or_else(|e| panic!("{}: {e}", checkpoint.display()));
    }
    assert!(!dir.join("weights-step32.safetensors").exists());
    // The rates hold for the first half, then decay: at the last step (23 of 24) to ~0.03.
    let scales: Vec<f32> = log
        .split("lr x")
        .skip(1)
        .map(|t| t[..5].parse().unwrap())
        .collect();
    assert_eq!(scales.len(), 3, "{log}");
    assert_eq!(scales[0], 1.0, "{log}");
    assert!(scales[2] > 0.01 && scales[2] < 0.05, "{log}");
    assert!(log.contains("(albedo 1: "), "{log}");

    // The diagnosis tool reads the same shards and weights (cumulus-104 is a validation volume).
    let log = run_module(
        &python,
        "mrpnn_train.diagnose",
        &[
            "--split",
            "validation",
            "--data",
            path(&dir),
            "--weights",
            path(&weights),
            "--by-shard",
        ],
    );
    assert!(log.contains("validation: 1 shards, 96 points"), "{log}");
    assert!(log.contains("S(0.9)/S(1) | points"), "{log}");
    // The density table has one row per band, the shard's 96 points in exactly one of them.
    let bands: Vec<&str> = log
        .lines()
        .skip_while(|l| !l.starts_with("density scale"))
        .skip(1)
        .take(6)
        .collect();
    assert_eq!(bands.len(), 6, "{log}");
    let counted: u32 = bands
        .iter()
        .flat_map(|row| {
            let cells = row.split('|').nth(1).unwrap_or("");
            let fields: Vec<&str> = cells.split_whitespace().collect();
            fields
                .chunks(3)
                .map(|c| c[0].parse::<u32>().unwrap_or(0))
                .collect::<Vec<_>>()
        })
        .sum();
    assert_eq!(counted, 96, "{log}");
    // --by-shard: one row per g value of the shard (2 x 48 points), each with finite ratios (0
    // where a barely trained network outputs nothing).
    let rows: Vec<&str> = log
        .lines()
        .filter(|l| l.starts_with("cumulus-104"))
        .collect();
    assert_eq!(rows.len(), 2, "{log}");
    for row in rows {
        let cells: Vec<&str> = row.split_whitespace().collect();
        let points = row
            .split('|')
            .nth(1)
            .and_then(|c| c.split_whitespace().next());
        assert_eq!(points, Some("48"), "{row}");
        // Albedo 0.8, 0.9 and 1.
        for ratio in &cells[cells.len() - 3..] {
            let r: f64 = ratio.parse().unwrap_or(f64::NAN);
            assert!(r.is_finite() && r >= 0.0, "{row}");
        }
    }

    // The view score's ratios are diagnose's --by-shard ratios (mean prediction / mean label
    // per shard and g at albedo 0.8, 0.9, 1), computed by other code on the same points.
    let views = run_module(
        &python,
        "mrpnn_train.views",
        &[
            "--data",
            path(&dir),
            "--weights",
            path(&weights),
            "--worst",
            "4",
            "--by-thickness",
        ],
    );
    assert!(views.contains("4 views, 192 points"), "{views}");
    let mut matched = 0;
    for row in log.lines().filter(|l| l.starts_with("cumulus-104")) {
        let cells: Vec<&str> = row.split_whitespace().collect();
        let g = row
            .split('|')
            .next()
            .unwrap()
            .split_whitespace()
            .last()
            .unwrap();
        let (line, ratios) = view_row(&views, &format!("(g {g}):"));
        assert_eq!(ratios.len(), 3, "{line}");
        for (ours, theirs) in ratios.iter().zip(&cells[cells.len() - 3..]) {
            let theirs: f64 = theirs.parse().unwrap();
            assert!((ours - theirs).abs() <= 0.006, "{line} against {row}");
        }
        // --by-thickness: the quintiles' ratios, weighted by their label shares, give the
        // view's own ratio at albedo 1 back (the last of the three).
        let (thick, numbers) = view_row(&views, &format!("(g {g}) at albedo 1"));
        assert_eq!(numbers.len(), 10, "{thick}");
        let (quintiles, shares) = numbers.split_at(5);
        assert!((shares.iter().sum::<f64>() - 1.0).abs() <= 0.003, "{thick}");
        let weighted: f64 = quintiles.iter().zip(shares).map(|(r, s)| r * s).sum();
        assert!(
            (weighted - ratios[2]).abs() <= 0.01,
            "{thick} against {line}"
        );
        matched += 1;
    }
    assert_eq!(matched, 2, "{log}\n{views}");

    // The throughput bench runs the trainer's loop on the same shards and prints one row per
    // batch size, the first its own baseline.
    let bench = run_module(
        &python,
        "mrpnn_train.bench",
        &[
            "--data",
            path(&dir),
            "--batches",
            "4",
            "8",
            "--repeats",
            "2",
            "--seconds",
            "0.2",
        ],
    );
    let rows: Vec<Vec<&str>> = bench
        .lines()
        .skip_while(|l| !l.starts_with("batch |"))
        .skip(1)
        .map(|l| l.split(" | ").collect())
        .collect();
    assert_eq!(rows.len(), 2, "{bench}");
    for (row, batch) in rows.iter().zip(["4", "8"]) {
        assert_eq!(row[0], batch, "{bench}");
        let rate: f64 = row[1].replace(',', "").parse().unwrap_or(0.0);
        assert!(rate > 0.0, "{bench}");
    }
    assert_eq!(rows[0][2], "1.00", "{bench}");

    // The Rust loader accepts the export unchanged.
    let w = Weights::load(&weights).unwrap();
    let p = std::fs::read(&parity).unwrap();
    let (dshape, descs) = tensor(&p, "descriptor");
    let (_, albedo) = tensor(&p, "albedo");
    let (_, yhat) = tensor(&p, "yhat");
    let (_, s_ms) = tensor(&p, "s_ms");
    let n = dshape[0];
    assert!(n >= 32, "{n} parity rows");
    let net = Network::new(w.clone());
    let mut worst_cpu = 0f32;
    let mut inputs = Vec::new();
    for i in 0..n {
        let d = descriptor(&descs[i * DESCRIPTOR_WIDTH..(i + 1) * DESCRIPTOR_WIDTH]);
        let (f, pool) = net.features(&d);
        let y = net.albedo_stage(&f, &pool, &d, albedo[i]);
        let rel = (y - yhat[i]).abs() / yhat[i].abs().max(1e-2);
        worst_cpu = worst_cpu.max(rel);
        let s = decode(y, albedo[i]);
        assert!(
            (s - s_ms[i]).abs() <= 1e-4 * s_ms[i].abs().max(1e-2),
            "row {i}: CPU S_ms {s} vs trainer {}",
            s_ms[i]
        );
        inputs.push((d, albedo[i]));
    }
    let gpu = NetworkPass::new(&ctx)
        .unwrap()
        .evaluate(&ctx, &NetworkWeights::upload(&ctx, &w), &inputs)
        .unwrap();
    let mut worst_gpu = 0f32;
    for (i, s) in gpu.iter().enumerate() {
        let rel = (s - s_ms[i]).abs() / s_ms[i].abs().max(1e-2);
        worst_gpu = worst_gpu.max(rel);
    }
    eprintln!(
        "parity over {n} rows: CPU yhat max rel {worst_cpu:.2e}, GPU S_ms max rel {worst_gpu:.2e}"
    );
    assert!(
        worst_cpu <= 1e-4,
        "CPU forward differs from the trainer: {worst_cpu}"
    );
    assert!(
        worst_gpu <= 1e-4,
        "GPU kernel differs from the trainer: {worst_gpu}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--steep-albedo-max`: the high-order and steepest draws take albedos up to the cap and none at
/// exactly 1, while the other draws keep the full law (with its share at exactly 1).
#[test]
fn steep_draws_keep_below_their_albedo_cap() {
    let test = "steep_draws_keep_below_their_albedo_cap";
    let Some(python) = python_or_skip(test) else {
        return;
    };
    // 64 points whose light comes at collision order 200 (steepest: S(0.9) / S(1) ~ 0), and 64
    // lit at order 1 (not steep), all at g 0.
    let script = "import json\nimport numpy as np\nfrom mrpnn_train import data\n\
        o = np.zeros((128, 256), np.float32); o[:64, 199] = 1.0; o[64:, 0] = 1.0\n\
        d = np.zeros((128, 578), np.float32)\n\
        sets = data._draw_sets({'density_scale': 1.0}, d, o, 2, high_order_draws=2, \
        steepest_draws=3, steep_albedo_max=0.9)\n\
        rng = np.random.default_rng(5)\nout = []\n\
        for rows, top in sets:\n\
        \x20   a = data.draw_albedo(rng, rows.shape[0], 0.25, 0.05, top)\n\
        \x20   out.append([rows.shape[0], top, float(a.min()), float(a.max()), int((a == 1).sum())])\n\
        print(json.dumps(out))";
    let out = mrpnn_testkit::output_of(
        std::process::Command::new(&python)
            .current_dir(repo_root().join("training"))
            .args(["-c", script]),
    );
    let sets: Vec<(usize, f32, f32, f32, usize)> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(sets.len(), 2 + 2 + 3, "{sets:?}");
    for &(n, top, lo, hi, at_one) in &sets[..2] {
        assert_eq!((n, top), (128, 1.0), "{sets:?}");
        assert!(lo >= 0.05 && hi == 1.0 && at_one > 10, "{sets:?}");
    }
    for &(n, top, lo, hi, at_one) in &sets[2..] {
        assert_eq!((n, top), (64, 0.9), "{sets:?}");
        assert!(
            lo >= 0.05 && hi <= 0.9 && hi > 0.85 && at_one == 0,
            "{sets:?}"
        );
    }
}

/// The trainer's step computes its labels on its device in float32 (`model.s_ms`); the host's
/// float64 sum (`data.s_ms_at`) is its twin, used for the validation sets. On per-order sums
/// that fall off at many rates over 512 orders, at albedos of the training law, they must agree
/// to 1e-5 relative: float32 rounding of a^k (|k ln a| ulps) and of a 512-term positive sum stays
/// below that, while a wrong order offset or exponent is off by a factor of a.
#[test]
fn device_labels_match_the_host_sums() {
    let test = "device_labels_match_the_host_sums";
    let Some(python) = python_or_skip(test) else {
        return;
    };
    let script = "import json\nimport numpy as np\nimport jax.numpy as jnp\n\
        from mrpnn_train import data, model\n\
        rng = np.random.default_rng(3)\n\
        n = 4096\n\
        decay = rng.uniform(1.0, 300.0, (n, 1))\n\
        o = (rng.random((n, 512)) * np.exp(-np.arange(512) / decay)).astype(np.float32)\n\
        a = data.draw_albedo(rng, n, 0.25)\n\
        host = data.s_ms_at(o, a).astype(np.float64)\n\
        dev = np.asarray(model.s_ms(jnp.asarray(o), jnp.asarray(a))).astype(np.float64)\n\
        print(json.dumps([float(np.max(np.abs(dev - host) / host)), float(host.min())]))";
    let out = mrpnn_testkit::output_of(
        std::process::Command::new(&python)
            .current_dir(repo_root().join("training"))
            .args(["-c", script]),
    );
    let (worst, smallest): (f64, f64) = serde_json::from_slice(&out.stdout).unwrap();
    assert!(smallest > 0.0, "every label is positive: {smallest}");
    assert!(
        worst < 1e-5,
        "device labels differ from the host's by {worst} relative"
    );
}

/// The trainer keeps its own copy of the network's tables (`training/mrpnn_train/model.py`): the
/// stencil layer sizes and starts, the descriptor width, the parameter count and the tensor
/// layout must equal crates/nn's.
#[test]
fn trainer_tables_match_crates_nn() {
    let test = "trainer_tables_match_crates_nn";
    let Some(python) = python_or_skip(test) else {
        return;
    };
    let out = mrpnn_testkit::output_of(
        std::process::Command::new(&python)
            .current_dir(repo_root().join("training"))
            .args([
                "-c",
                "import json\nfrom mrpnn_train import model as m\nprint(json.dumps({'sizes': list(m.LAYER_SIZES), \
                 'starts': list(m.LAYER_STARTS), 'points': m.POINTS, 'width': m.DESCRIPTOR_WIDTH, \
                 'parameters': m.PARAMETER_COUNT, 'layout': [[n, list(s)] for n, s in m.layout()]}))",
            ]),
    );
    let py: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stencil = mrpnn_nn::Stencil::mrpnn();
    let starts = stencil.layer_starts();
    let sizes: Vec<usize> = stencil.layers.iter().map(|l| l.len()).collect();
    let layout: Vec<serde_json::Value> = mrpnn_nn::layout()
        .iter()
        .map(|t| serde_json::json!([t.name, t.shape()]))
        .collect();
    let rust = serde_json::json!({
        "sizes": sizes,
        "starts": starts[..starts.len() - 1],
        "points": POINTS,
        "width": DESCRIPTOR_WIDTH,
        "parameters": mrpnn_nn::PARAMETER_COUNT,
        "layout": layout,
    });
    for key in ["sizes", "starts", "points", "width", "parameters", "layout"] {
        assert_eq!(
            py[key], rust[key],
            "model.py's {key} differs from crates/nn's"
        );
    }
}
