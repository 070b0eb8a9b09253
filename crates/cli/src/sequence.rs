//! Frame sequences: a path with a frame pattern (`####`, one `#` per digit, or printf's `%04d`)
//! and a frame range (`--frames 1-24`), as Houdini, EmberGen and Blender number their caches.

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
}
