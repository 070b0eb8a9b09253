//! The viewer in a real window under Xvfb (`xvfb-run`): it opens the default scene, accumulates,
//! screenshots itself, and the cloud must be in the picture; then a change of g through the
//! app's state must rebuild the phase LUT only. Uses the shipped weights. Needs xvfb-run and a
//! Vulkan adapter; says SKIPPED otherwise, unless MRPNN_REQUIRE_GPU=1 makes that a failure.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn viewer_shows_the_cloud_and_g_rebuilds_only_the_lut() {
    let test = "viewer_shows_the_cloud_and_g_rebuilds_only_the_lut";
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        let why = "xvfb-run is not installed (apt-get install xvfb xauth)";
        return mrpnn_testkit::skip(test, why, "MRPNN_REQUIRE_GPU");
    }
    let weights = mrpnn_testkit::shipped_weights();
    let dir = std::env::temp_dir().join(format!("mrpnn-viewer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("shot.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_mrpnn-viewer"))
        .arg("--weights")
        .arg(&weights)
        .args([
            "--size",
            "96",
            "--frames",
            "4",
            "--check-rebuilds",
            "--screenshot",
        ])
        .arg(&shot)
        .arg("--save-as")
        .arg(dir.join("saved"))
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "viewer failed: {stdout}\n{stderr}");
    eprintln!("viewer: {stdout}{stderr}");
    assert!(
        stdout.contains("density mips 0, transmittance fields 0, phase LUT 1"),
        "{stdout}"
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    // The viewport (96 x 96) sits top right, beside the controls and above the status line;
    // count the cloud's grey-white pixels there only.
    let (w, h) = img.dimensions();
    let mut bright = 0;
    for y in 0..h / 3 {
        for x in w / 2..w {
            let p = img.get_pixel(x, y);
            // Cloud pixels are grey-white (near-equal channels, well above the black background).
            let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
            if r > 60 && (r - g).abs() < 12 && (g - b).abs() < 12 && r < 250 {
                bright += 1;
            }
        }
    }
    eprintln!("screenshot {w} x {h}: {bright} cloud-like pixels");
    assert!(
        bright > 300,
        "no cloud in the viewport ({bright} grey pixels)"
    );

    // The saved scene, rendered by `mrpnn render` with the same seed and frame count, gives the
    // viewer's image (the only difference: the sun direction is re-normalised on load).
    let mrpnn = PathBuf::from(env!("CARGO_BIN_EXE_mrpnn-viewer")).with_file_name("mrpnn");
    if !mrpnn.exists() {
        let why = "the mrpnn binary is not built (cargo test --workspace builds it)";
        return mrpnn_testkit::skip(test, why, "MRPNN_REQUIRE_GPU");
    }
    let rendered = dir.join("rendered.exr");
    mrpnn_testkit::output_of(
        Command::new(&mrpnn)
            .arg("render")
            .arg(dir.join("saved.toml"))
            .arg("--weights")
            .arg(&weights)
            .args(["--spp", "4", "--seed", "1", "--out"])
            .arg(&rendered),
    );
    let a = mrpnn_imaging::Image::read_exr(&dir.join("saved.exr")).unwrap();
    let b = mrpnn_imaging::Image::read_exr(&rendered).unwrap();
    let m = mrpnn_imaging::compare(&b, &a).unwrap();
    eprintln!("saved scene re-rendered by mrpnn render vs the viewer's image: {m:?}");
    assert!(m.relative_rmse < 1e-3, "{m:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A volume sequence plays: the viewer opens `cloud.####.vdb`, shows its frames one after the
/// other (each loaded while the one before renders) and says how long a frame took with its
/// rebuilds.
#[test]
fn viewer_plays_a_volume_sequence() {
    let test = "viewer_plays_a_volume_sequence";
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        let why = "xvfb-run is not installed (apt-get install xvfb xauth)";
        return mrpnn_testkit::skip(test, why, "MRPNN_REQUIRE_GPU");
    }
    let dir = std::env::temp_dir().join(format!("mrpnn-viewer-seq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in 1..=3u64 {
        let grid = mrpnn_volume::procedural::cumulus(24, f);
        mrpnn_volume::save(&grid, &dir.join(format!("cloud.{f:04}.vdb"))).unwrap();
    }
    // A stuck playback fails the test in 5 minutes instead of hanging it.
    let out = Command::new("timeout")
        .args(["300", "xvfb-run", "-a", "-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_mrpnn-viewer"))
        .arg(dir.join("cloud.####.vdb"))
        .arg("--weights")
        .arg(mrpnn_testkit::shipped_weights())
        .args(["--size", "32", "--play", "--frames", "3", "--screenshot"])
        .arg(dir.join("shot.png"))
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "viewer failed: {stderr}");
    eprintln!("viewer: {stderr}");
    let played = stderr
        .split("sequence: ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse::<u32>().ok());
    assert!(played.is_some_and(|n| n >= 3), "{stderr}");
    assert!(
        stderr.contains("ms per frame with its rebuilds"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
