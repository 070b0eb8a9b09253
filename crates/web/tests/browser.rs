//! The page in a real browser: headless Chromium opens `check.html` of the built site
//! (`scripts/web.sh build`, target/web/), which renders the default cloud on the browser's
//! WebGPU (SwiftShader here) and POSTs the image back to this test's server; the test renders
//! the same frames natively (lavapipe) with the same code (`mrpnn_web::render_frames`) and
//! compares.
//!
//! Tolerance: the two float paths differ (Tint/SwiftShader against naga/lavapipe, exact against
//! filtered lookups), so a rounding difference can flip a delta-tracking decision and a path
//! then continues on other random numbers: the images differ by noise, not by estimator. The
//! test measures that noise's scale as the distance between two native seeds and allows the
//! page's image at most that plus a margin (1.5x + 0.5 tone-mapped RMSE x100) from the native one
//! at its own seed, and its mean brightness within 5%. A blank page, a placeholder, or another
//! image (another scene, the network off) is many times further.

use mrpnn_imaging::{Image, compare};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const SIZE: u32 = 32;
const FRAMES: u32 = 8;
const SEED: u32 = 1;

fn site() -> PathBuf {
    mrpnn_testkit::repository().join("target/web")
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        _ => "application/octet-stream",
    }
}

/// Serves `root` on 127.0.0.1 (GET) and sends each POST's body down the channel.
fn serve(root: PathBuf) -> (u16, mpsc::Receiver<String>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let mut reader = BufReader::new(stream);
            let mut request = String::new();
            if reader.read_line(&mut request).is_err() {
                continue;
            }
            let mut length = 0usize;
            loop {
                let mut line = String::new();
                if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    length = v.trim().parse().unwrap_or(0);
                }
            }
            let mut parts = request.split_whitespace();
            let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or("/"));
            let (status, kind, body) = if method == "POST" {
                let mut body = vec![0u8; length];
                let _ = reader.read_exact(&mut body);
                let _ = tx.send(String::from_utf8_lossy(&body).into_owned());
                ("200 OK", "text/plain", Vec::new())
            } else {
                let path = root.join(
                    target
                        .split('?')
                        .next()
                        .unwrap_or("")
                        .trim_start_matches('/'),
                );
                match std::fs::read(&path) {
                    Ok(bytes) => ("200 OK", content_type(&path), bytes),
                    Err(_) => ("404 Not Found", "text/plain", b"not found".to_vec()),
                }
            };
            let mut out = reader.into_inner();
            let _ = write!(
                out,
                "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            );
            let _ = out.write_all(&body);
        }
    });
    (port, rx)
}

fn native(ctx: &mrpnn_render::GpuContext, seed: u32) -> mrpnn_web::Rendered {
    let settings = mrpnn_web::check_settings(SIZE, SIZE);
    pollster::block_on(mrpnn_web::render_frames(ctx, &settings, FRAMES, seed)).unwrap()
}

#[test]
fn the_page_renders_the_native_image_in_headless_chromium() {
    let test = "the_page_renders_the_native_image_in_headless_chromium";
    let why = if Command::new("chromium").arg("--version").output().is_err() {
        Some("chromium is not installed (apt-get install chromium)".to_string())
    } else if !site().join("check.html").exists() {
        Some(format!(
            "{} is not built (scripts/web.sh build)",
            site().display()
        ))
    } else {
        None
    };
    if let Some(why) = why {
        mrpnn_testkit::skip(test, &why, "MRPNN_REQUIRE_BROWSER");
        return;
    }
    let Some(ctx) = mrpnn_testkit::gpu_or_skip(test, mrpnn_render::GpuContext::new()) else {
        return;
    };
    let (port, reports) = serve(site());
    let profile = std::env::temp_dir().join(format!("mrpnn-chromium-{}", std::process::id()));
    let url = format!(
        "http://127.0.0.1:{port}/check.html?width={SIZE}&height={SIZE}&frames={FRAMES}&seed={SEED}&report=/report"
    );
    let mut browser = Command::new("chromium")
        .args([
            "--headless=new",
            "--no-sandbox",
            "--enable-unsafe-webgpu",
            &format!("--user-data-dir={}", profile.display()),
            &url,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let report = reports.recv_timeout(Duration::from_secs(900));
    let page_s = started.elapsed().as_secs_f64();
    let _ = browser.kill();
    let _ = browser.wait();
    let _ = std::fs::remove_dir_all(&profile);
    let report: serde_json::Value =
        serde_json::from_str(&report.expect("the page reported nothing within 900 s")).unwrap();
    assert!(
        report["error"].is_null(),
        "the page failed: {}",
        report["error"]
    );
    let pixels: Vec<f32> = report["pixels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(pixels.len(), (SIZE * SIZE * 3) as usize);
    let page = Image {
        width: SIZE,
        height: SIZE,
        pixels: pixels.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
    };
    let (native_run, other_seed) = (native(&ctx, SEED), native(&ctx, SEED + 1));
    let here = native_run.image;
    let against = compare(&page, &here).unwrap();
    let noise = compare(&other_seed.image, &here).unwrap();
    let ms = |key: &str| report[key].as_f64().unwrap_or(f64::NAN);
    eprintln!(
        "page ({}, headless Chromium): setup {:.0} ms, {FRAMES} frames {:.0} ms ({:.0} ms/frame), {page_s:.1} s with the browser's start; native ({}): setup {:.0} ms, frames {:.0} ms ({:.0} ms/frame)",
        report["adapter"].as_str().unwrap_or("?"),
        ms("setup_ms"),
        ms("frames_ms"),
        ms("frames_ms") / FRAMES as f64,
        ctx.describe(),
        native_run.setup_ms,
        native_run.frames_ms,
        native_run.frames_ms / FRAMES as f64
    );
    eprintln!(
        "page against native at {SIZE} x {SIZE}: tone-mapped RMSE x100 {:.3}, mean ratio {:.4}, {} of {} pixels bit-identical; two native seeds: {:.3}",
        against.tonemapped_rmse_x100,
        against.mean_ratio,
        against.identical_pixels,
        SIZE * SIZE,
        noise.tonemapped_rmse_x100
    );
    assert!(!page.has_non_finite());
    assert!(
        mrpnn_imaging::luminance(here.mean().map(|v| v as f32)) > 0.01,
        "the native image is blank"
    );
    assert!(
        against.tonemapped_rmse_x100 <= 1.5 * noise.tonemapped_rmse_x100 + 0.5,
        "the page's image is {:.3} from the native one, two native seeds {:.3}",
        against.tonemapped_rmse_x100,
        noise.tonemapped_rmse_x100
    );
    assert!(
        (against.mean_ratio - 1.0).abs() < 0.05,
        "{}",
        against.mean_ratio
    );
}
