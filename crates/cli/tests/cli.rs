//! The `mrpnn` binary end to end on tiny inputs.

use std::path::{Path, PathBuf};
use std::process::Command;

fn mrpnn(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mrpnn"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mrpnn-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn fixture(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn info_prints_dimensions_placement_and_memory() {
    let (ok, out, err) = mrpnn(&["info", &fixture("vdb/fog_blosc.vdb")]);
    assert!(ok, "{err}");
    assert!(out.contains("dimensions: 17 x 11 x 15"), "{out}");
    assert!(out.contains("active voxels: 1669"), "{out}");
    assert!(
        out.contains("placement in the unit cube") && out.contains("GPU memory"),
        "{out}"
    );
    let (ok, _, err) = mrpnn(&["info", "missing.vdb"]);
    assert!(!ok && err.contains("missing.vdb"), "{err}");
}

#[test]
fn convert_writes_and_refuses_to_overwrite() {
    let dir = temp_dir("convert");
    let out = dir.join("blob.vol").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&["convert", &fixture("vdb/fog_blosc.vdb"), &out]);
    assert!(ok, "{err}");
    let (ok, _, err) = mrpnn(&["convert", &fixture("vdb/fog_blosc.vdb"), &out]);
    assert!(!ok && err.contains("--force"), "{err}");
    let (ok, info, _) = mrpnn(&["info", &out]);
    assert!(ok && info.contains("17 x 11 x 15"), "{info}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `.vdb` out: a volume and a cloudscape written as OpenVDB read back with the same voxels;
/// the .vdb-only options are refused for other formats, a cloudscape for a dense format.
#[test]
fn convert_writes_sparse_openvdb() {
    let dir = temp_dir("convert-vdb");
    let vdb = dir.join("blob.vdb").to_string_lossy().into_owned();
    let (ok, out, err) = mrpnn(&["convert", &fixture("vdb/fog_blosc.vdb"), &vdb, "--half"]);
    assert!(ok, "{err}");
    assert!(out.contains("1669 active voxels"), "{out}");
    let (ok, info, _) = mrpnn(&["info", &vdb]);
    assert!(
        ok && info.contains("17 x 11 x 15") && info.contains("active voxels: 1669"),
        "{info}"
    );
    let big = dir.join("field.vdb").to_string_lossy().into_owned();
    let (ok, out, err) = mrpnn(&[
        "convert",
        "cloudscape:96x64x96:2",
        &big,
        "--compression",
        "zip",
    ]);
    assert!(ok && out.contains("active voxels in"), "{out}{err}");
    let (ok, info, err) = mrpnn(&["info", &big]);
    assert!(ok, "{err}");
    // "wrote PATH: N active voxels in ..." against info's "active voxels: N".
    let written = out
        .split(" active voxels in")
        .next()
        .unwrap()
        .rsplit(' ')
        .next();
    let read = info
        .split("active voxels: ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next();
    assert_eq!(written, read, "{out} / {info}");
    let vol = dir.join("blob.vol").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&["convert", &vdb, &vol, "--half"]);
    assert!(!ok && err.contains("for a .vdb output"), "{err}");
    let (ok, _, err) = mrpnn(&["convert", "cloudscape:64x64x64", &vol]);
    assert!(!ok && err.contains("give a .vdb output"), "{err}");
    let (ok, _, err) = mrpnn(&["convert", "cloudscape:64x64", &big, "--force"]);
    assert!(!ok && err.contains("cloudscape:XxYxZ"), "{err}");
    // A sheared grid keeps its voxel steps through .vdb, and is refused by axis-aligned formats.
    let sheared = dir.join("sheared.vdb").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&["convert", &fixture("vdb/sheared.vdb"), &sheared]);
    assert!(ok, "{err}");
    let (ok, info, _) = mrpnn(&["info", &sheared]);
    assert!(ok && info.contains("y (0.5000, 1.0000, 0.0000)"), "{info}");
    let (ok, _, err) = mrpnn(&["convert", &sheared, &vol]);
    assert!(!ok && err.contains("rotated, sheared"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sequence by one command: every frame's image, and after one is lost (an interrupt) the
/// same command renders only that one; patterns and ranges are checked before any work.
#[test]
fn render_writes_a_sequence_and_resumes_it() {
    let test = "render_writes_a_sequence_and_resumes_it";
    if mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()).is_none() {
        return;
    }
    let dir = temp_dir("sequence");
    for f in 1..=3 {
        let v = dir
            .join(format!("cloud.{f:04}.vdb"))
            .to_string_lossy()
            .into_owned();
        let (ok, _, err) = mrpnn(&["convert", &format!("cloudscape:48x32x48:{f}"), &v]);
        assert!(ok, "{err}");
    }
    let scene = dir.join("seq.toml");
    std::fs::write(
        &scene,
        "[volume]\npath = \"cloud.%04d.vdb\"\ndensity_scale = 20.0\n[camera]\nwidth = 12\nheight = 10\n",
    )
    .unwrap();
    let scene = scene.to_string_lossy().into_owned();
    let out = dir.join("frame.####.exr").to_string_lossy().into_owned();
    let frame = |f: u32| dir.join(format!("frame.{f:04}.exr"));
    let args = [
        "render", &scene, "--frames", "1-3", "--spp", "2", "--out", &out,
    ];
    let (ok, stdout, err) = mrpnn(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("wrote 3 frames"), "{stdout}");
    assert!((1..=3).all(|f| frame(f).exists()));
    let before = std::fs::read(frame(1)).unwrap();
    std::fs::remove_file(frame(2)).unwrap();
    let (ok, stdout, err) = mrpnn(&args);
    assert!(ok, "{err}");
    assert!(
        err.contains("2 of 3 frames already written, 1 to render"),
        "{err}"
    );
    assert!(
        stdout.contains("wrote 1 frames") && frame(2).exists(),
        "{stdout}"
    );
    assert_eq!(
        std::fs::read(frame(1)).unwrap(),
        before,
        "a written frame was redone"
    );
    let (ok, _, err) = mrpnn(&["render", &scene, "--spp", "1", "--out", &out]);
    assert!(!ok && err.contains("give --frames"), "{err}");
    let still = dir.join("still.exr").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&["render", &scene, "--frames", "1-3", "--out", &still]);
    assert!(!ok && err.contains("frame pattern"), "{err}");
    let (ok, _, err) = mrpnn(&["render", &scene, "--frames", "3-1", "--out", &out]);
    assert!(!ok && err.contains("after the last"), "{err}");
    // The folder of numbered volumes is the same sequence (in the default scene); a single
    // image of it is refused naming the frames there.
    let folder = dir.to_string_lossy().into_owned();
    let by_folder = dir.join("folder.####.exr").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&[
        "render", &folder, "--frames", "3-3", "--spp", "1", "--out", &by_folder,
    ]);
    assert!(ok && dir.join("folder.0003.exr").exists(), "{err}");
    let (ok, _, err) = mrpnn(&["render", &folder, "--spp", "1", "--out", &still]);
    assert!(!ok && err.contains("frames 1 to 3 on disk"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reference_renders_a_scene_file_and_compare_reads_it() {
    let test = "reference_renders_a_scene_file_and_compare_reads_it";
    if mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()).is_none() {
        return;
    }
    let dir = temp_dir("reference");
    let scene = dir.join("tiny.toml");
    std::fs::write(
        &scene,
        format!(
            "[volume]\npath = {:?}\ndensity_scale = 20.0\n[sky]\nradiance = [0.2, 0.3, 0.5]\n[camera]\nwidth = 12\nheight = 10\n",
            fixture("dense/tiny.vol")
        ),
    )
    .unwrap();
    let exr = dir.join("a.exr").to_string_lossy().into_owned();
    let png = dir.join("a.png").to_string_lossy().into_owned();
    let (ok, out, err) = mrpnn(&[
        "reference",
        scene.to_str().unwrap(),
        "--spp",
        "8",
        "--out",
        &exr,
        "--png",
        &png,
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("12 x 10, 8 spp"), "{out}");
    let img = mrpnn_imaging::Image::read_exr(Path::new(&exr)).unwrap();
    assert_eq!((img.width, img.height), (12, 10));
    assert!(!img.has_non_finite() && img.mean()[2] > 0.0);
    assert!(Path::new(&png).exists());
    let (ok, out, err) = mrpnn(&["compare", &exr, &exr]);
    assert!(ok && out.contains("RMSE"), "{err}");
    let (ok, _, err) = mrpnn(&[
        "reference",
        scene.to_str().unwrap(),
        "--spp",
        "1",
        "--out",
        &exr,
    ]);
    assert!(!ok && err.contains("--force"), "{err}");
    std::fs::write(&scene, "[medium]\ng = 2.0\n").unwrap();
    let (ok, _, err) = mrpnn(&[
        "reference",
        scene.to_str().unwrap(),
        "--out",
        &dir.join("b.exr").to_string_lossy(),
    ]);
    assert!(!ok && err.contains("medium.g"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gen_data_and_quality_reject_bad_settings_before_any_work() {
    let dir = temp_dir("gen-data-bad");
    let out = dir.to_string_lossy().into_owned();
    let cases: [(&[&str], &str); 10] = [
        (&["gen-data", "--out", &out, "--shard", "3/2"], "0 <= K < N"),
        (&["gen-data", "--out", &out, "--walks", "0"], "walks is 0"),
        (
            &["gen-data", "--out", &out, "--volumes", "nope"],
            "unknown volume \"nope\"",
        ),
        (
            &["gen-data", "--out", &out, "--resolution", "4"],
            "resolution 4",
        ),
        (
            &["gen-data", "--out", &out, "--density-range", "128,64"],
            "density min <= max",
        ),
        (
            &["gen-data", "--out", &out, "--density-range", "0,inf"],
            "density min <= max",
        ),
        (
            &["gen-data", "--out", &out, "--g-range", "0.2,0.9"],
            "g min <= 0 <= g max",
        ),
        (
            &["gen-data", "--out", &out, "--g-range", "-0.5,1"],
            "g min <= 0 <= g max < 1",
        ),
        (
            &["gen-data", "--out", &out, "--path-vertices", "0"],
            "path vertices 0: must be in [1, 8]",
        ),
        (&["quality", "--volumes", "nope"], "unknown volume \"nope\""),
    ];
    for (args, want) in cases {
        let (ok, _, err) = mrpnn(args);
        assert!(!ok && err.contains(want), "{args:?}: {err}");
    }
    // Nothing was written for the refused runs.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

/// Mean of the reference-noise column (the last) of `mrpnn quality --reference-noise`'s table.
fn mean_reference_noise(table: &str) -> f64 {
    let noise: Vec<f64> = table
        .lines()
        .filter(|l| l.starts_with("| cumulus-1 |"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            assert_eq!(cells.len(), 13, "{l}");
            // No baseline: its brightness is "-"; ours is a finite ratio to the reference.
            assert_eq!(cells[9], "-", "{l}");
            let brightness: f64 = cells[10].parse().unwrap();
            assert!(brightness.is_finite() && brightness > 0.0, "{l}");
            cells[11].parse().unwrap()
        })
        .collect();
    assert_eq!(noise.len(), 18, "{table}");
    assert!(noise.iter().all(|v| v.is_finite() && *v > 0.0), "{table}");
    noise.iter().sum::<f64>() / noise.len() as f64
}

#[test]
fn quality_reference_noise_falls_with_samples() {
    let test = "quality_reference_noise_falls_with_samples";
    if mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()).is_none() {
        return;
    }
    let images = temp_dir("quality-images").join("cells");
    let images = images.to_string_lossy().into_owned();
    let run = |spp: &str, extra: &[&str]| {
        let mut args = vec![
            "quality",
            "--volumes",
            "cumulus-1",
            "--size",
            "8",
            "--resolution",
            "32",
            "--frames",
            "1",
            "--spp",
            spp,
            "--reference-noise",
        ];
        args.extend_from_slice(extra);
        let (ok, out, err) = mrpnn(&args);
        assert!(ok, "{err}");
        assert!(out.contains("| reference noise |"), "{out}");
        (mean_reference_noise(&out), out)
    };
    // The first run also writes its images (--images): 18 cells x reference, single, ours.
    let ((few, table), (many, _)) = (run("4", &["--images", &images]), run("256", &[]));
    // Monte Carlo noise falls as 1/sqrt(spp): 64x the samples would give 1/8 of it. Measured
    // here ~0.28 (the bounded tone map caps the error at a few spp, and the phase function's
    // peak at g 0.857 makes a heavy tail that converges late), so the bound is 1/2; a second
    // reference drawn with the same seed would give 0 and fail the positivity check above.
    assert!(many < 0.5 * few, "noise {few} at 4 spp, {many} at 256 spp");

    assert_eq!(std::fs::read_dir(&images).unwrap().count(), 54);
    // The written images are the ones the table measured: `compare` on one pair gives the
    // table's brightness cell.
    let file = |kind: &str| format!("{images}/cumulus-1-front-g0.857-a1_1_1-{kind}.exr");
    let (ok, out, err) = mrpnn(&["compare", &file("ours"), &file("reference")]);
    assert!(ok, "{err}");
    let ratio: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("mean luminance ratio:"))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(f64::NAN);
    let row = table
        .lines()
        .find(|l| l.starts_with("| cumulus-1 | front | 0.857 | [1.0, 1.0, 1.0] |"))
        .unwrap_or_default();
    let cell: f64 = row
        .split('|')
        .map(str::trim)
        .nth(10)
        .and_then(|c| c.parse().ok())
        .unwrap_or(f64::NAN);
    // The table rounds to 3 decimals, `compare` to 4.
    assert!((ratio - cell).abs() <= 0.00051, "{ratio} vs {row}");
    // A second run would overwrite them: refused without --force, before any work.
    let (ok, _, err) = mrpnn(&["quality", "--volumes", "cumulus-1", "--images", &images]);
    assert!(!ok && err.contains("--force"), "{err}");
    std::fs::remove_dir_all(Path::new(&images).parent().unwrap()).unwrap();
}

#[test]
fn quality_label_points_labels_the_points_its_cells_render() {
    let test = "quality_label_points_labels_the_points_its_cells_render";
    if mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()).is_none() {
        return;
    }
    let dir = temp_dir("label-points").join("views");
    let out = dir.to_string_lossy().into_owned();
    let args = [
        "quality",
        "--volumes",
        "cumulus-1",
        "--size",
        "8",
        "--resolution",
        "32",
        "--walks",
        "8",
        "--label-points",
        &out,
    ];
    let (ok, stdout, err) = mrpnn(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("9 shards"), "{stdout}");
    // The hint names the split diagnose must read: the volume's own.
    assert!(stdout.contains("--split test --by-shard"), "{stdout}");
    // One shard per light and g, listed by the manifest as the test split.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let shards = manifest["shards"].as_array().unwrap();
    assert_eq!(shards.len(), 9, "{manifest}");
    // The default scene's camera, which the table renders with.
    let eye = [0.0f32, 0.0, 1.6];
    for s in shards {
        assert_eq!(s["split"], "test", "{s}");
        let bytes = std::fs::read(dir.join(s["file"].as_str().unwrap())).unwrap();
        let (shape, query) = mrpnn_testkit::f32_tensor(&bytes, "query");
        let (_, labels) = mrpnn_testkit::f32_tensor(&bytes, "label_mean");
        let (dshape, descriptors) = mrpnn_testkit::f32_tensor(&bytes, "descriptor");
        let n = shape[0];
        // 24^2 rays (3 x 3 per pixel); the cloud covers part of the image.
        assert!(n > 50 && n < 576, "{n} points in {s}");
        assert_eq!(dshape, [n, mrpnn_nn::DESCRIPTOR_WIDTH]);
        assert!(descriptors.iter().all(|v| v.is_finite()), "{s}");
        assert!(labels.iter().all(|v| v.is_finite() && *v >= 0.0), "{s}");
        assert!(labels.iter().any(|v| *v > 0.0), "{s}");
        for q in query.chunks_exact(7) {
            // Inside the unit cube, on the camera ray of its view direction.
            assert!(q[..3].iter().all(|c| c.abs() <= 0.5 + 1e-4), "{q:?}");
            let to: Vec<f32> = (0..3).map(|k| q[k] - eye[k]).collect();
            let len = to.iter().map(|v| v * v).sum::<f32>().sqrt();
            let along: f32 = (0..3).map(|k| to[k] / len * q[3 + k]).sum();
            assert!(along > 1.0 - 1e-4, "{q:?}");
        }
    }
    // The side light's shards hold its direction.
    let side = shards
        .iter()
        .find(|s| s["file"] == "cumulus-1-side-g0.5.safetensors")
        .unwrap();
    assert_eq!(side["light"], "[1.0, 0.0, 0.0]", "{side}");
    // A rerun would overwrite them: refused without --force, before any work.
    let (ok, _, err) = mrpnn(&args);
    assert!(!ok && err.contains("--force"), "{err}");
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}

/// Every command that writes checks where before it works: a missing folder, an existing file
/// without --force, before loading weights or opening the GPU (so within a second or two).
#[test]
fn outputs_that_cannot_be_written_are_refused_before_any_work() {
    let dir = temp_dir("outputs");
    let missing = dir
        .join("missing")
        .join("x.exr")
        .to_string_lossy()
        .into_owned();
    let existing = dir.join("there.md");
    std::fs::write(&existing, "keep").unwrap();
    let existing = existing.to_string_lossy().into_owned();
    let cases: [&[&str]; 7] = [
        &["render", "--out", &missing],
        &["reference", "--out", &missing],
        &["render", "--out", &existing],
        &["bench-report", "--out", &missing],
        &["bench-skip", "--out", &existing],
        &["quality", "--out", &missing],
        &["convert", "builtin:cloud", &missing],
    ];
    for args in cases {
        let started = std::time::Instant::now();
        let (ok, _, err) = mrpnn(args);
        assert!(
            !ok && (err.contains("does not exist") || err.contains("--force")),
            "{args:?}: {err}"
        );
        assert!(
            started.elapsed().as_secs_f64() < 10.0,
            "{args:?} worked before refusing"
        );
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("there.md")).unwrap(),
        "keep"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn import_weights_writes_the_authors_network_and_states_its_licence() {
    let test = "import_weights_writes_the_authors_network_and_states_its_licence";
    let Some(header) = mrpnn_testkit::reference_or_skip(test, "NNWeight.cuh") else {
        return;
    };
    let Some(reference) = mrpnn_testkit::reference_or_skip(test, "mrpnn-official.safetensors")
    else {
        return;
    };
    let dir = temp_dir("import");
    let out = dir.join("authors.safetensors");
    let (h, o) = (header.to_string_lossy(), out.to_string_lossy());
    let (ok, stdout, err) = mrpnn(&["import-weights", &h, &o]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("GPL-3.0") && stdout.contains("146 tensors"),
        "{stdout}"
    );
    let (ours, theirs) = (
        mrpnn_nn::Weights::load(&out).unwrap(),
        mrpnn_nn::Weights::load(&reference).unwrap(),
    );
    for t in mrpnn_nn::layout() {
        let bits = |w: &mrpnn_nn::Weights| {
            w.get(&t.name)
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&ours), bits(&theirs), "{}", t.name);
    }
    // Not overwritten without --force; a header that is not one is refused, nothing written.
    let (ok, _, err) = mrpnn(&["import-weights", &h, &o]);
    assert!(!ok && err.contains("--force"), "{err}");
    let bad = dir.join("bad.cuh");
    std::fs::write(
        &bad,
        "__device__ __constant__ float LD01W[2] = {1.0,2.0};\n",
    )
    .unwrap();
    let other = dir.join("other.safetensors");
    let (ok, _, err) = mrpnn(&[
        "import-weights",
        &bad.to_string_lossy(),
        &other.to_string_lossy(),
    ]);
    assert!(!ok && err.contains("no array LSE01W"), "{err}");
    assert!(!other.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `render` and `reference` take a volume file where a scene goes, as the viewer does: the
/// volume in the default scene (its camera, light and medium), not a TOML parse error.
#[test]
fn render_and_reference_take_a_volume_file() {
    let test = "render_and_reference_take_a_volume_file";
    if mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()).is_none() {
        return;
    }
    let dir = temp_dir("volume-input");
    // The second one sheared and non-uniformly scaled (an AffineMap), rendered as placed.
    for name in ["fog_blosc", "sheared"] {
        let volume = fixture(&format!("vdb/{name}.vdb"));
        for command in ["render", "reference"] {
            let exr = dir
                .join(format!("{name}-{command}.exr"))
                .to_string_lossy()
                .into_owned();
            let (ok, out, err) = mrpnn(&[command, &volume, "--spp", "1", "--out", &exr]);
            assert!(ok, "{name} {command}: {err}");
            assert!(out.contains("256 x 256"), "{name} {command}: {out}");
            let img = mrpnn_imaging::Image::read_exr(Path::new(&exr)).unwrap();
            assert!(
                !img.has_non_finite() && img.mean()[1] > 0.0,
                "{name} {command}"
            );
        }
    }
    let missing = dir.join("missing.vdb").to_string_lossy().into_owned();
    let out = dir.join("x.exr").to_string_lossy().into_owned();
    let (ok, _, err) = mrpnn(&["render", &missing, "--out", &out]);
    assert!(!ok && err.contains("missing.vdb"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
