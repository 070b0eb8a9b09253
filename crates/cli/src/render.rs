//! `mrpnn render`: the neural renderer on a scene, to EXR (and PNG).

use crate::output::OutputArgs;
use crate::progress;
use mrpnn_render::{GpuContext, NetworkMode, RenderSettings, Renderer};
use std::path::PathBuf;

/// Options of `mrpnn render`.
#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// Scene file (TOML), or a volume file rendered in the default scene (its camera, light and
    /// medium); default: the embedded default scene.
    pub scene: Option<PathBuf>,
    /// Network weights (safetensors); default: the shipped weights.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Frames (samples per pixel) to accumulate.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: u32,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
    /// Leave the network out (single scattering only), for comparison.
    #[arg(long)]
    pub single_scatter_only: bool,
    /// Sky directions the network predicts for (0..=15; 0 leaves sky in-scattering out), each
    /// with its own transmittance fields.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(0..=15))]
    pub sky_directions: u32,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
    /// Render a sequence: frames FIRST-LAST of a volume path with a frame pattern
    /// (cloud.####.vdb or cloud.%04d.vdb, in the scene or as the volume argument), one image
    /// per frame to an --out (and --png) with a pattern too (out.####.exr). Frames whose image
    /// exists are skipped (an interrupted sequence resumes), unless --force.
    #[arg(long)]
    pub frames: Option<String>,
}

impl RenderArgs {
    /// The render settings for `scene` with these options.
    fn settings(&self, scene: &mrpnn_scene::Scene) -> RenderSettings {
        RenderSettings {
            sky_directions: self.sky_directions,
            ..RenderSettings::from_scene(scene)
        }
    }

    /// Whether the network runs.
    fn mode(&self) -> NetworkMode {
        if self.single_scatter_only {
            NetworkMode::SingleScatterOnly
        } else {
            NetworkMode::Enabled
        }
    }
}

pub fn run(a: &RenderArgs) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(frames) = &a.frames {
        return run_sequence(a, mrpnn_volume::sequence::parse_frames(frames)?);
    }
    if mrpnn_volume::sequence::has_pattern(&a.output.out.to_string_lossy()) {
        return Err(format!(
            "--out {} has a frame pattern: give --frames FIRST-LAST to render a sequence",
            a.output.out.display()
        )
        .into());
    }
    a.output.check()?;
    let weights_path = mrpnn_nn::resolve_weights_path(a.weights.as_deref())?;
    let weights = mrpnn_nn::Weights::load(&weights_path)?;
    let launch = std::time::Instant::now();
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    crate::scene_input::say_loaded(&grid, launch);
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let settings = a.settings(&scene);
    let t0 = std::time::Instant::now();
    let mut renderer = Renderer::with_volume(&ctx, &weights, a.kernel.options(), &grid, &settings)?;
    eprintln!(
        "volume uploaded, kernels compiled and features built in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let bar = progress::bar(a.spp as u64, "frames");
    let image = renderer.render_mode(&ctx, &settings, a.spp, a.seed, a.mode(), |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    if image.has_non_finite() {
        return Err(
            "the render produced non-finite pixels (please report this with the scene)".into(),
        );
    }
    a.output.write(&image)?;
    println!(
        "wrote {} ({} x {}, {} frames, weights {}) in {:.2} s (kernels and features included); \
         mean luminance {:.6}",
        a.output.out.display(),
        settings.width,
        settings.height,
        a.spp,
        weights_path.display(),
        t0.elapsed().as_secs_f64(),
        mrpnn_imaging::luminance(image.mean().map(|v| v as f32))
    );
    Ok(())
}

/// `mrpnn render --frames`: one image per frame of a volume sequence, the kernels compiled
/// once, each frame's volume loaded on a second thread while the one before renders (two
/// volumes in memory at most), progress and ETA over the sequence.
fn run_sequence(
    a: &RenderArgs,
    frames: std::ops::RangeInclusive<u32>,
) -> Result<(), Box<dyn std::error::Error>> {
    use mrpnn_volume::sequence::{frame_path, has_pattern};
    let scene = crate::scene_input::scene(a.scene.as_deref())?;
    let volumes = scene.volume.path.clone();
    if !has_pattern(&volumes) {
        return Err(format!(
            "--frames needs a volume path with a frame pattern (cloud.####.vdb or cloud.%04d.vdb); {volumes} has none"
        )
        .into());
    }
    let patterned = |p: &std::path::Path| has_pattern(&p.to_string_lossy());
    if !patterned(&a.output.out) || a.output.png.as_deref().is_some_and(|p| !patterned(p)) {
        return Err(
            "--frames needs --out (and --png) with a frame pattern, e.g. out.####.exr".into(),
        );
    }
    let total = frames.clone().count();
    let written = |o: &crate::output::OutputArgs| {
        o.out.exists() && o.png.as_deref().is_none_or(|p| p.exists())
    };
    let todo: Vec<u32> = frames
        .filter(|f| a.output.force || !written(&a.output.for_frame(*f)))
        .collect();
    if todo.len() < total {
        eprintln!(
            "resuming: {} of {total} frames already written, {} to render (--force renders them all)",
            total - todo.len(),
            todo.len()
        );
    }
    let Some(&first) = todo.first() else {
        println!("all {total} frames are written");
        return Ok(());
    };
    let weights_path = mrpnn_nn::resolve_weights_path(a.weights.as_deref())?;
    let weights = mrpnn_nn::Weights::load(&weights_path)?;
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let settings = a.settings(&scene);
    let load = |f: u32| {
        let path = frame_path(&volumes, f);
        std::thread::spawn(move || mrpnn_volume::load_volume(&path))
    };
    let t0 = std::time::Instant::now();
    let bar = progress::bar(todo.len() as u64, "sequence frames");
    let mut next = Some(load(first));
    let mut renderer: Option<Renderer> = None;
    for (i, &f) in todo.iter().enumerate() {
        let volume = next
            .take()
            .expect("loaded before")
            .join()
            .map_err(|_| "loading a frame's volume panicked")?
            .map_err(|e| format!("frame {f}: {e}"))?;
        next = todo.get(i + 1).map(|&after| load(after));
        match &mut renderer {
            None => {
                renderer = Some(Renderer::with_volume(
                    &ctx,
                    &weights,
                    a.kernel.options(),
                    &volume,
                    &settings,
                )?)
            }
            Some(r) => r.set_volume(&ctx, &volume)?,
        }
        drop(volume);
        let r = renderer.as_mut().expect("made above");
        let image = r.render_mode(&ctx, &settings, a.spp, a.seed, a.mode(), |_, _| {})?;
        if image.has_non_finite() {
            return Err(format!("frame {f}: the render produced non-finite pixels").into());
        }
        a.output.for_frame(f).write(&image)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    println!(
        "wrote {} frames ({}) in {seconds:.2} s: {:.0} ms per frame, its volume's upload and features included",
        todo.len(),
        a.output.for_frame(first).out.display(),
        1000.0 * seconds / todo.len() as f64
    );
    Ok(())
}
