//! WGSL sources of the passes, one file per pass under `shaders/`, each prefixed with the
//! shared helpers of `shaders/common.wgsl`.

/// Shared helpers (trilinear sampling, phase function, cube exit).
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");
const DENSITY_MIPS: &str = include_str!("../../../shaders/density_mips.wgsl");
const TRANSMITTANCE_FIELDS: &str = include_str!("../../../shaders/transmittance_fields.wgsl");
const PHASE_LUT: &str = include_str!("../../../shaders/phase_lut.wgsl");
/// Shared Monte Carlo medium code (density, majorant grid, tracking, RNG, HG sampling).
pub const MEDIUM: &str = include_str!("../../../shaders/medium.wgsl");
const PATH_TRACE: &str = include_str!("../../../shaders/path_trace.wgsl");
const MRPNN: &str = include_str!("../../../shaders/mrpnn.wgsl");
const TONEMAP: &str = include_str!("../../../shaders/tonemap.wgsl");
const FMA_PEAK: &str = include_str!("../../../shaders/fma_peak.wgsl");
const LABEL_WALKS: &str = include_str!("../../../shaders/label_walks.wgsl");

fn with_common(src: &str) -> String {
    format!("{COMMON}\n{src}")
}

/// The density mips pass (entry points `resample_level0`, `reduce`).
pub fn density_mips() -> String {
    with_common(DENSITY_MIPS)
}

/// The transmittance fields pass (entry point `main`).
pub fn transmittance_fields() -> String {
    with_common(TRANSMITTANCE_FIELDS)
}

/// The phase LUT pass (entry point `main`).
pub fn phase_lut() -> String {
    with_common(PHASE_LUT)
}

/// The reference path tracer (entry point `main`).
pub fn path_trace() -> String {
    format!("{COMMON}\n{MEDIUM}\n{PATH_TRACE}")
}

/// The MRPNN render kernel with the fused network (entry points `render`, `evaluate_points`,
/// `evaluate_network`).
pub fn mrpnn() -> String {
    format!("{COMMON}\n{MEDIUM}\n{MRPNN}")
}

/// Training labels (entry points `walks`, `first_collisions`).
pub fn label_walks() -> String {
    format!("{COMMON}\n{MEDIUM}\n{LABEL_WALKS}")
}

/// The FMA-rate microbenchmark (entry point `main`).
pub fn fma_peak() -> String {
    FMA_PEAK.to_string()
}

/// The display pass (entry point `main`).
pub fn tonemap() -> String {
    TONEMAP.to_string()
}

/// Every pass as (name, complete source), for validation.
pub fn all() -> Vec<(&'static str, String)> {
    vec![
        ("density_mips", density_mips()),
        ("transmittance_fields", transmittance_fields()),
        ("phase_lut", phase_lut()),
        ("path_trace", path_trace()),
        ("mrpnn", mrpnn()),
        ("tonemap", tonemap()),
        ("label_walks", label_walks()),
        ("fma_peak", fma_peak()),
    ]
}

#[cfg(test)]
mod tests {
    use wgpu::naga;

    /// Every shader parses and validates with naga, without a GPU.
    #[test]
    fn all_shaders_validate_with_naga() {
        for (name, src) in super::all() {
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
        }
    }

    /// f32 everywhere: no float literal without its `f` suffix (e.g. `1.0` instead of `1.0f`).
    #[test]
    fn float_literals_are_f32() {
        let re_like = |line: &str| {
            let b = line.as_bytes();
            let mut i = 0;
            while i < b.len() {
                if b[i].is_ascii_digit()
                    && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
                {
                    let start = i;
                    while i < b.len()
                        && (b[i].is_ascii_digit()
                            || b[i] == b'.'
                            || b[i] == b'e'
                            || b[i] == b'-' && b[i - 1] == b'e')
                    {
                        i += 1;
                    }
                    let lit = &line[start..i];
                    let suffix = b.get(i).copied();
                    if (lit.contains('.') || lit.contains('e')) && suffix != Some(b'f') {
                        return Some(lit.to_string());
                    }
                    if !lit.contains('.')
                        && !lit.contains('e')
                        && !matches!(suffix, Some(b'u' | b'i' | b'f'))
                    {
                        return Some(lit.to_string());
                    }
                } else {
                    i += 1;
                }
            }
            None
        };
        for (name, src) in super::all() {
            for (n, line) in src.lines().enumerate() {
                let code = line.split("//").next().unwrap();
                if code.trim_start().starts_with('@') {
                    continue; // attributes: @binding(0), @workgroup_size(4, 4, 4)
                }
                if let Some(lit) = re_like(code) {
                    panic!(
                        "{name}:{}: untyped literal {lit:?} in `{}`",
                        n + 1,
                        line.trim()
                    );
                }
            }
        }
    }
}
