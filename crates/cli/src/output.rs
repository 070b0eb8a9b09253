//! Where commands write, checked before any work starts: an existing file is kept unless
//! `--force`, and the folder must exist and take a file (a probe is written and removed), so a
//! long render never ends in a failed write.

use mrpnn_imaging::{Image, ToneMap};
use mrpnn_volume::sequence::frame_path;
use std::path::{Path, PathBuf};

/// Writes and removes a probe file in `dir`, so that a missing or read-only folder fails now.
fn probe(dir: &Path) -> Result<(), String> {
    let shown = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    if !shown.is_dir() {
        return Err(format!(
            "{} does not exist or is not a folder (create it first)",
            shown.display()
        ));
    }
    let file = shown.join(format!(".mrpnn-write-probe-{}", std::process::id()));
    std::fs::write(&file, b"").map_err(|e| format!("cannot write in {}: {e}", shown.display()))?;
    let _ = std::fs::remove_file(&file);
    Ok(())
}

/// Checks that `path` can be written: not existing (unless `force`), in a writable folder.
pub fn check_file(path: &Path, force: bool) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!("{} is a folder, not a file", path.display()));
    }
    if path.exists() && !force {
        return Err(format!(
            "{} exists; pass --force to overwrite it",
            path.display()
        ));
    }
    probe(path.parent().unwrap_or(Path::new("")))
}

/// Creates the folder `dir` (and its parents) if needed and checks that it takes files.
pub fn check_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    probe(dir)
}

/// Where and how `render` and `reference` write their image.
#[derive(clap::Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output EXR (linear f32 RGB).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a tone-mapped PNG.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// PNG tone map: aces or clamp.
    #[arg(long, default_value = "aces")]
    pub tonemap: ToneMap,
    /// PNG exposure, stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

impl OutputArgs {
    /// Checks, before any work, that every output can be written ([`check_file`]).
    pub fn check(&self) -> Result<(), String> {
        check_file(&self.out, self.force)?;
        if let Some(p) = &self.png {
            check_file(p, self.force)?;
        }
        Ok(())
    }

    /// Writes the EXR and, if asked, the PNG, each through `NAME.partial.EXT` and a rename,
    /// so an interrupted write never leaves a half image under the name (which a sequence's
    /// resume would skip, and which would replace a good file).
    pub fn write(&self, image: &Image) -> Result<(), Box<dyn std::error::Error>> {
        write_atomically(&self.out, |p| Ok(image.write_exr(p)?))?;
        if let Some(png) = &self.png {
            write_atomically(png, |p| {
                Ok(image.write_png(p, self.tonemap, self.exposure)?)
            })?;
        }
        Ok(())
    }

    /// The outputs of frame `n` of a sequence: the paths' frame patterns filled in.
    pub fn for_frame(&self, n: u32) -> OutputArgs {
        let fill = |p: &Path| PathBuf::from(frame_path(&p.to_string_lossy(), n));
        OutputArgs {
            out: fill(&self.out),
            png: self.png.as_deref().map(fill),
            ..self.clone()
        }
    }
}

fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), Box<dyn std::error::Error>> {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path.extension().unwrap_or_default().to_string_lossy();
    let partial = path.with_file_name(format!("{stem}.partial.{ext}"));
    write(&partial)?;
    std::fs::rename(&partial, path)?;
    Ok(())
}

/// An optional markdown report file (`--out`, `--force`) that a benchmark also prints.
pub fn write_report(out: Option<&Path>, markdown: &str) -> Result<(), String> {
    print!("{markdown}");
    if let Some(out) = out {
        std::fs::write(out, markdown).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_checked_before_work() {
        let dir = std::env::temp_dir().join(format!("mrpnn-output-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing").join("x.exr");
        let e = check_file(&missing, false).unwrap_err();
        assert!(e.contains("does not exist"), "{e}");
        let existing = dir.join("there.exr");
        std::fs::write(&existing, b"keep").unwrap();
        let e = check_file(&existing, false).unwrap_err();
        assert!(e.contains("--force"), "{e}");
        assert!(check_file(&existing, true).is_ok());
        assert_eq!(
            std::fs::read(&existing).unwrap(),
            b"keep",
            "checking writes nothing"
        );
        assert!(check_file(&dir, true).unwrap_err().contains("is a folder"));
        assert!(check_dir(&dir.join("a").join("b")).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
