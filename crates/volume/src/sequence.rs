//! Volume sequences: a path with a frame pattern (`####`, one `#` per digit, or printf's
//! `%04d`), or a folder of numbered files, and a frame range (`--frames 1-24`), as Houdini,
//! EmberGen and Blender number their caches.

use std::ops::RangeInclusive;

/// Where the pattern is in `s` and how many digits it asks for.
fn pattern(s: &str) -> Option<(usize, usize, usize)> {
    if let Some(start) = s.find('#') {
        let len = s[start..].chars().take_while(|c| *c == '#').count();
        return Some((start, len, len));
    }
    let start = s.find('%')?;
    let rest = &s[start + 1..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    rest[digits.len()..].starts_with('d').then(|| {
        let width = digits.trim_start_matches('0').parse().unwrap_or(1);
        (start, digits.len() + 2, width)
    })
}

/// Whether `s` holds a frame pattern.
pub fn has_pattern(s: &str) -> bool {
    pattern(s).is_some()
}

/// `s` with frame `n` in place of its pattern, zero-padded to the pattern's width; `s` itself
/// if it has none.
pub fn frame_path(s: &str, n: u32) -> String {
    match pattern(s) {
        Some((start, len, width)) => {
            format!("{}{n:0width$}{}", &s[..start], &s[start + len..])
        }
        None => s.to_string(),
    }
}

/// The frame numbers of the files on disk that `s`'s pattern names (any number of digits,
/// at least the pattern's width), sorted; none for a path without a pattern.
pub fn frames_on_disk(s: &str) -> Vec<u32> {
    let Some((start, len, width)) = pattern(s) else {
        return Vec::new();
    };
    let path = std::path::Path::new(s);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name_start = s.len() - path.file_name().map_or(0, |n| n.len());
    if start < name_start {
        return Vec::new();
    }
    let (prefix, suffix) = (&s[name_start..start], &s[start + len..]);
    let mut frames: Vec<u32> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let digits = name.strip_prefix(prefix)?.strip_suffix(suffix)?;
            (digits.len() >= width && digits.bytes().all(|b| b.is_ascii_digit()))
                .then(|| digits.parse().ok())
                .flatten()
        })
        .collect();
    frames.sort_unstable();
    frames
}

/// A volume path as given, or for a folder of numbered volume files (`cache/` holding
/// `cloud_0001.vdb`, `cloud_0002.vdb`, ...) the frame pattern naming them (`cache/cloud_####.vdb`,
/// as wide as the shortest number); an error naming what the folder holds when it is not one
/// such sequence.
pub fn volume_path(s: &str) -> Result<String, String> {
    let dir = std::path::Path::new(s);
    if !dir.is_dir() {
        return Ok(s.to_string());
    }
    // (text before the last digit run, text after it) -> (files, narrowest digit run).
    let mut runs: std::collections::BTreeMap<(String, String), (usize, usize)> = Default::default();
    for entry in std::fs::read_dir(dir).map_err(|e| format!("{s}: {e}"))? {
        let Some(name) = entry.ok().and_then(|e| e.file_name().into_string().ok()) else {
            continue;
        };
        if crate::VolumeFormat::from_path(std::path::Path::new(&name)).is_none() {
            continue;
        }
        let stem_end = name.rfind('.').unwrap_or(name.len());
        let Some(end) = name[..stem_end]
            .rfind(|c: char| c.is_ascii_digit())
            .map(|i| i + 1)
        else {
            continue;
        };
        let start = name[..end]
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1);
        let key = (name[..start].to_string(), name[end..].to_string());
        let run = runs.entry(key).or_insert((0, usize::MAX));
        run.0 += 1;
        run.1 = run.1.min(end - start);
    }
    let mut found: Vec<String> = runs
        .iter()
        .map(|((prefix, suffix), (files, width))| {
            let pattern = format!("{prefix}{}{suffix}", "#".repeat(*width));
            format!("{} ({files} files)", dir.join(pattern).to_string_lossy())
        })
        .collect();
    match runs.len() {
        1 => {
            let ((prefix, suffix), (_, width)) = runs.into_iter().next().expect("one run");
            let pattern = format!("{prefix}{}{suffix}", "#".repeat(width));
            Ok(dir.join(pattern).to_string_lossy().into_owned())
        }
        0 => Err(format!(
            "{s}: a folder with no numbered volume files (.vdb, .vol, .bin, .raw)"
        )),
        _ => {
            found.truncate(4);
            Err(format!(
                "{s}: a folder with several sequences; give one as a pattern: {}",
                found.join(", ")
            ))
        }
    }
}

/// `A-B` (inclusive) or `A`.
pub fn parse_frames(s: &str) -> Result<RangeInclusive<u32>, String> {
    let bad = || format!("--frames {s}: expected FIRST-LAST (e.g. 1-24) or one frame number");
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (a, b),
        None => (s, s),
    };
    let (a, b) = (
        a.trim().parse::<u32>().map_err(|_| bad())?,
        b.trim().parse::<u32>().map_err(|_| bad())?,
    );
    if a > b {
        return Err(format!("--frames {s}: the first frame is after the last"));
    }
    Ok(a..=b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_are_filled_and_padded() {
        assert_eq!(frame_path("cloud.####.vdb", 7), "cloud.0007.vdb");
        assert_eq!(frame_path("cloud.%04d.vdb", 12), "cloud.0012.vdb");
        assert_eq!(frame_path("out_%d.exr", 3), "out_3.exr");
        assert_eq!(frame_path("out.##.exr", 123), "out.123.exr");
        assert_eq!(frame_path("still.exr", 5), "still.exr");
        assert!(has_pattern("a.#.vdb") && !has_pattern("a.100%.vdb"));
        assert_eq!(parse_frames("1-24").unwrap(), 1..=24);
        assert_eq!(parse_frames("5").unwrap(), 5..=5);
        assert!(parse_frames("9-2").is_err() && parse_frames("x").is_err());
    }

    #[test]
    fn the_frames_on_disk_are_found() {
        let dir = std::env::temp_dir().join(format!("mrpnn-seq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in [
            "c.0003.vdb",
            "c.0001.vdb",
            "c.0012.vdb",
            "c.01.vdb",
            "c.0002.vol",
            "d.0004.vdb",
        ] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let pattern = dir.join("c.####.vdb").to_string_lossy().into_owned();
        assert_eq!(frames_on_disk(&pattern), vec![1, 3, 12]);
        assert!(frames_on_disk(&dir.join("c.0001.vdb").to_string_lossy()).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_of_numbered_files_is_its_pattern() {
        let dir = std::env::temp_dir().join(format!("mrpnn-seq-dir-{}", std::process::id()));
        let one = dir.join("one");
        std::fs::create_dir_all(&one).unwrap();
        for name in [
            "smoke_v2_0010.vdb",
            "smoke_v2_0009.vdb",
            "smoke_v2_10000.vdb",
            "notes.txt",
        ] {
            std::fs::write(one.join(name), b"").unwrap();
        }
        let pattern = volume_path(&one.to_string_lossy()).unwrap();
        assert_eq!(pattern, one.join("smoke_v2_####.vdb").to_string_lossy());
        assert_eq!(frames_on_disk(&pattern), vec![9, 10, 10000]);
        std::fs::write(one.join("other.0001.vol"), b"").unwrap();
        let e = volume_path(&one.to_string_lossy()).unwrap_err();
        assert!(
            e.contains("several sequences") && e.contains("other.####.vol"),
            "{e}"
        );
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let e = volume_path(&empty.to_string_lossy()).unwrap_err();
        assert!(e.contains("no numbered volume files"), "{e}");
        assert_eq!(volume_path("c.vdb").unwrap(), "c.vdb");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
