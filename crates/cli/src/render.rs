//! `mrpnn render`: the neural renderer on a scene, to EXR (and PNG).

use crate::progress;
use mrpnn_imaging::ToneMap;
use mrpnn_render::mrpnn::NetworkMode;
use mrpnn_render::{GpuContext, RenderSettings, Renderer};
use std::path::{Path, PathBuf};

/// Where the shipped weights live, relative to the repository root.
pub const SHIPPED_WEIGHTS: &str = "assets/weights/mrpnn.safetensors";

/// The shipped weights: in the working directory's `assets/`, or in the source tree this
/// binary was built from.
pub fn shipped_weights() -> Result<PathBuf, String> {
    let candidates = [
        PathBuf::from(SHIPPED_WEIGHTS),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(SHIPPED_WEIGHTS),
    ];
    candidates.iter().find(|p| p.exists()).cloned().ok_or_else(|| {
        format!(
            "no weights given and none shipped yet ({SHIPPED_WEIGHTS} is missing: the project's own \
             trained weights are not released yet). Pass a weights file with --weights FILE \
             (a safetensors file in the layout of crates/nn, e.g. the authors' weights converted)"
        )
    })
}

/// Options of `mrpnn render`.
pub struct RenderArgs {
    pub scene: Option<PathBuf>,
    pub weights: Option<PathBuf>,
    pub spp: u32,
    pub out: PathBuf,
    pub png: Option<PathBuf>,
    pub seed: u32,
    pub tone_map: ToneMap,
    pub exposure: f32,
    pub force: bool,
    pub single_scatter_only: bool,
}

pub fn run(a: &RenderArgs) -> Result<(), Box<dyn std::error::Error>> {
    crate::scene_input::check_overwrite(&a.out, a.force)?;
    if let Some(p) = &a.png {
        crate::scene_input::check_overwrite(p, a.force)?;
    }
    let weights_path = match &a.weights {
        Some(p) => p.clone(),
        None => shipped_weights()?,
    };
    let weights = mrpnn_nn::Weights::load(&weights_path)?;
    let (scene, grid) = crate::scene_input::load(a.scene.as_deref())?;
    let ctx = GpuContext::new()?;
    eprintln!("adapter: {}", ctx.describe());
    let settings = RenderSettings::from_scene(&scene);
    let mut renderer = Renderer::new(&ctx, &weights)?;
    let t0 = std::time::Instant::now();
    renderer.set_volume(&ctx, &grid)?;
    let mode = if a.single_scatter_only {
        NetworkMode::SingleScatterOnly
    } else {
        NetworkMode::Enabled
    };
    let bar = progress::bar(a.spp as u64, "frames");
    let image = renderer.render_mode(&ctx, &settings, a.spp, a.seed, mode, |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    if image.has_non_finite() {
        return Err(
            "the render produced non-finite pixels (please report this with the scene)".into(),
        );
    }
    image.write_exr(&a.out)?;
    if let Some(p) = &a.png {
        image.write_png(p, a.tone_map, a.exposure)?;
    }
    println!(
        "wrote {} ({} x {}, {} frames, weights {}) in {:.2} s; mean luminance {:.6}",
        a.out.display(),
        settings.width,
        settings.height,
        a.spp,
        weights_path.display(),
        t0.elapsed().as_secs_f64(),
        mrpnn_imaging::luminance(image.mean().map(|v| v as f32))
    );
    Ok(())
}
