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

#[test]
fn reference_renders_a_scene_file_and_compare_reads_it() {
    if std::env::var("MRPNN_REQUIRE_GPU").as_deref() != Ok("1")
        && mrpnn_render::GpuContext::new().is_err()
    {
        eprintln!("SKIPPED reference_renders_a_scene_file_and_compare_reads_it: no Vulkan adapter");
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
    let cases: [(&[&str], &str); 5] = [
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
        (&["quality", "--volumes", "nope"], "unknown volume \"nope\""),
    ];
    for (args, want) in cases {
        let (ok, _, err) = mrpnn(args);
        assert!(!ok && err.contains(want), "{args:?}: {err}");
    }
    // Nothing was written for the refused runs.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}
