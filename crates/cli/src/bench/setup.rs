//! `mrpnn bench-setup`: what a user waits for, setup included. Per scene, `mrpnn render` to its
//! error floor against `mrpnn reference` to the same error, each the wall clock of a fresh
//! process (this binary, run as a user runs it: adapter, kernels, volume, features, frames,
//! the EXR written).
//!
//! How the sample counts are chosen (in this process, against the cached high-spp reference of
//! `bench-error`): MRPNN's frames are the first count whose error is within 5% of its error
//! after `--frames` (its floor, as `bench-error` takes it); the path tracer's samples per pixel
//! the first of a ~1.25x ladder whose error is at most MRPNN's at those frames. The fresh
//! processes render those counts with the same seeds, and their images are measured again.

use super::Result;
use super::reference_image;
use mrpnn_imaging::{Image, compare};
use mrpnn_render::{GpuContext, Renderer};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The command's arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchSetupArgs {
    /// Scene files (TOML) or volume files (in the default scene); none: the embedded default
    /// scene.
    pub scenes: Vec<PathBuf>,
    /// Network weights (default: the shipped weights).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Reference samples per pixel.
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(16..))]
    pub reference_spp: u32,
    /// MRPNN frames whose error is the floor.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(2..))]
    pub frames: u32,
    /// Most path-tracer samples per pixel.
    #[arg(long, default_value_t = 2048, value_parser = clap::value_parser!(u32).range(1..))]
    pub max_spp: u32,
    /// Override the scenes' image size (square, pixels).
    #[arg(long)]
    pub size: Option<u32>,
    /// Fresh-process runs of each command (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: u32,
    /// Also time an older `mrpnn` binary's fresh processes at the same counts, alternating
    /// with this one's (before/after figures from one run; it runs with its own default
    /// kernel options).
    #[arg(long)]
    pub compare_with: Option<PathBuf>,
    /// Reference cache directory (default: $XDG_CACHE_HOME/mrpnn or ~/.cache/mrpnn).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Write the markdown table here too (refuses to overwrite without --force).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite --out.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub kernel: crate::kernel_args::KernelArgs,
}

/// The seed both methods render with, here and in the fresh processes.
const SEED: u32 = 1;

/// One scene's row.
struct Row {
    name: String,
    size: (u32, u32),
    frames: u32,
    mrpnn_error: f64,
    mrpnn_s: f64,
    mrpnn_fresh_error: f64,
    spp: u32,
    pt_error: f64,
    pt_s: f64,
    pt_fresh_error: f64,
    /// The older binary's wall clocks (MRPNN, path tracer), with `--compare-with`.
    old_s: Option<(f64, f64)>,
}

fn error_of(img: &Image, reference: &Image) -> Result<f64> {
    Ok(compare(img, reference)?.tonemapped_rmse_x100)
}

/// The ladder of sample counts the path tracer is measured at: 1, 2, .., 8, then ~1.25x steps.
fn ladder(max: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (1..=8).collect();
    while *v.last().expect("non-empty") < max {
        let last = *v.last().expect("non-empty");
        v.push(((last as f64 * 1.25).ceil() as u32).min(max));
    }
    v.retain(|&n| n <= max);
    v
}

/// The wall clock of `cmd`, seconds (it must succeed).
fn wall(cmd: &mut Command) -> Result<f64> {
    let t = Instant::now();
    let out = cmd.output()?;
    if !out.status.success() {
        return Err(format!(
            "{cmd:?} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )
        .into());
    }
    Ok(t.elapsed().as_secs_f64())
}

fn run_scene(
    a: &BenchSetupArgs,
    ctx: &GpuContext,
    renderer: &mut Renderer,
    scene_path: Option<&Path>,
    work: &Path,
) -> Result<Row> {
    let (scene, grid, settings, name) = super::load_scene(scene_path, a.size)?;
    renderer.set_volume(ctx, &grid)?;
    let reference = reference_image::cached(
        &a.cache,
        ctx,
        renderer,
        &scene,
        &grid,
        &settings,
        a.reference_spp,
        &name,
    )?;

    // MRPNN's curve, frame by frame.
    let bar = crate::progress::bar(
        (a.frames + a.max_spp) as u64,
        &format!("{name}: frames + spp"),
    );
    let mut p = renderer.start_mrpnn(ctx, &settings, SEED)?;
    let mut errors = Vec::new();
    for _ in 0..a.frames {
        renderer.advance_mrpnn(ctx, &mut p, 1)?;
        errors.push(error_of(&p.image(ctx)?, &reference)?);
        bar.inc(1);
    }
    drop(p);
    let floor = *errors.last().expect("frames >= 2");
    let frames = errors
        .iter()
        .position(|&e| e <= 1.05 * floor)
        .expect("the last qualifies")
        + 1;
    let mrpnn_error = errors[frames - 1];

    // The path tracer's first count on the ladder at or below that error.
    let mut q = renderer.start_reference(ctx, &settings, SEED)?;
    let mut found = None;
    for n in ladder(a.max_spp) {
        let more = n - q.samples();
        renderer.advance_reference(ctx, &mut q, more)?;
        bar.set_position((a.frames + n) as u64);
        let e = error_of(&q.estimate(ctx)?.image, &reference)?;
        if e <= mrpnn_error {
            found = Some((n, e));
            break;
        }
    }
    bar.finish_and_clear();
    let (spp, pt_error) = found.ok_or_else(|| {
        format!(
            "{name}: the path tracer does not reach MRPNN's error {mrpnn_error:.3} within {} spp \
             (raise --max-spp)",
            a.max_spp
        )
    })?;

    // Fresh processes, alternating, as a user runs them.
    let mut sized = scene.clone();
    (sized.camera.width, sized.camera.height) = (settings.width, settings.height);
    let scene_file = work.join(format!("{name}.toml"));
    std::fs::write(&scene_file, sized.to_toml())?;
    let (mrpnn_out, pt_out) = (work.join("mrpnn.exr"), work.join("reference.exr"));
    let this = std::env::current_exe()?;
    // The older binary runs with its own defaults (what a user of it got).
    let render = |exe: &Path| {
        let mut c = Command::new(exe);
        c.arg("render").arg(&scene_file);
        c.args([
            "--spp",
            &frames.to_string(),
            "--seed",
            &SEED.to_string(),
            "--force",
        ]);
        c.arg("--out").arg(&mrpnn_out);
        if let Some(w) = &a.weights {
            c.arg("--weights").arg(w);
        }
        if exe == this {
            c.args(a.kernel.as_args());
        }
        c
    };
    let trace = |exe: &Path| {
        let mut c = Command::new(exe);
        c.arg("reference").arg(&scene_file);
        c.args([
            "--spp",
            &spp.to_string(),
            "--seed",
            &SEED.to_string(),
            "--force",
        ]);
        c.arg("--out").arg(&pt_out);
        c
    };
    let (mut mrpnn_s, mut pt_s, mut old_mrpnn_s, mut old_pt_s) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for run in 0..a.runs {
        eprintln!("{name}: fresh processes, run {} of {}", run + 1, a.runs);
        if let Some(old) = &a.compare_with {
            old_mrpnn_s.push(wall(&mut render(old))?);
            old_pt_s.push(wall(&mut trace(old))?);
        }
        mrpnn_s.push(wall(&mut render(&this))?);
        pt_s.push(wall(&mut trace(&this))?);
    }
    Ok(Row {
        name,
        size: (settings.width, settings.height),
        frames: frames as u32,
        mrpnn_error,
        mrpnn_s: super::median(mrpnn_s),
        mrpnn_fresh_error: error_of(&Image::read_exr(&mrpnn_out)?, &reference)?,
        spp,
        pt_error,
        pt_s: super::median(pt_s),
        pt_fresh_error: error_of(&Image::read_exr(&pt_out)?, &reference)?,
        old_s: a
            .compare_with
            .is_some()
            .then(|| (super::median(old_mrpnn_s), super::median(old_pt_s))),
    })
}

/// Runs the table.
pub fn run(a: &BenchSetupArgs) -> Result<()> {
    if let Some(out) = &a.out {
        crate::output::check_file(out, a.force)?;
    }
    crate::output::check_dir(&reference_image::cache_dir(&a.cache))?;
    let (weights, ctx, adapter) = super::open(a.weights.as_deref())?;
    let mut renderer = Renderer::with_options(&ctx, &weights, a.kernel.options())?;
    let kernel = renderer.neural().describe();
    let work = std::env::temp_dir().join(format!("mrpnn-bench-setup-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let scenes: Vec<Option<&Path>> = if a.scenes.is_empty() {
        vec![None]
    } else {
        a.scenes.iter().map(|p| Some(p.as_path())).collect()
    };
    let mut rows = Vec::new();
    for s in scenes {
        let row = run_scene(a, &ctx, &mut renderer, s, &work);
        if row.is_err() {
            std::fs::remove_dir_all(&work).ok();
        }
        rows.push(row?);
    }
    std::fs::remove_dir_all(&work).ok();

    let mut md = String::new();
    writeln!(
        md,
        "Setup included: the wall clock of a fresh `mrpnn render` to MRPNN's error floor (the \
         first frame count within 5% of its error after {} frames) against a fresh `mrpnn \
         reference` to the same error (the first count of a 1.25x ladder), median of {} runs \
         each, alternating; error: tone-mapped RMSE x100 against {} spp path tracing, as \
         measured here and (in brackets) of the fresh processes' images. Adapter: {adapter}; \
         kernel: {kernel}. Made by `mrpnn bench-setup`.\n",
        a.frames, a.runs, a.reference_spp
    )?;
    let old_columns = match &a.compare_with {
        Some(old) => format!(
            " MRPNN wall clock, s, {} | path tracer's | path tracer / MRPNN |",
            old.display()
        ),
        None => String::new(),
    };
    writeln!(
        md,
        "| scene | size | MRPNN frames | its error | its wall clock, s | path tracer spp | its error | its wall clock, s | path tracer / MRPNN |{old_columns}"
    )?;
    writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|{}",
        if a.compare_with.is_some() {
            "---|---|---|"
        } else {
            ""
        }
    )?;
    for r in &rows {
        write!(
            md,
            "| {} | {}x{} | {} | {:.3} ({:.3}) | {:.2} | {} | {:.3} ({:.3}) | {:.2} | {:.2}x |",
            r.name,
            r.size.0,
            r.size.1,
            r.frames,
            r.mrpnn_error,
            r.mrpnn_fresh_error,
            r.mrpnn_s,
            r.spp,
            r.pt_error,
            r.pt_fresh_error,
            r.pt_s,
            r.pt_s / r.mrpnn_s
        )?;
        match r.old_s {
            Some((m, p)) => writeln!(md, " {m:.2} | {p:.2} | {:.2}x |", p / m)?,
            None => writeln!(md)?,
        }
    }
    crate::output::write_report(a.out.as_deref(), &md)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_ladder_climbs_to_its_top_and_stops() {
        let l = super::ladder(100);
        assert_eq!(&l[..8], &[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(*l.last().unwrap(), 100);
        assert!(
            l.windows(2)
                .all(|w| w[0] < w[1] && w[1] as f64 <= w[0] as f64 * 1.25 + 1.0)
        );
        assert_eq!(super::ladder(3), vec![1, 2, 3]);
    }
}
