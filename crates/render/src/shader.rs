//! WGSL modules with imports. Each file under `shaders/` begins with `#import NAME` lines, one
//! per module it uses (NAME: another file's stem, or [`NETWORK_LAYOUT`], the network's
//! constants generated from `crates/nn`). [`compose`] joins a file and everything it imports,
//! transitively, each module once and dependencies first, and keeps a line map, so that every
//! parse or validation error names the file and line it is in ([`ShaderError`]).
//!
//! Why a resolver of our own rather than naga_oil or WESL: an import here is the textual
//! include of a whole file, which is all the shaders need (no namespaces, no conditional
//! compilation); the composed text is plain WGSL with the names as written, so wgpu compiles it
//! exactly as it compiled the hand-joined text before (the same SPIR-V, the same images), naga
//! and driver messages show real names rather than mangled ones, and no dependency is added.

use std::fmt;
use wgpu::naga;

/// The module generated from `crates/nn` with the descriptor's and the records' sizes (see
/// [`network_layout`]).
pub const NETWORK_LAYOUT: &str = "network_layout";

/// The network itself, generated from `crates/nn`'s layout by [`crate::network_code`], its layers
/// as loops (what `#import network` gives unless an alias picks [`NETWORK_UNROLLED`]).
pub const NETWORK: &str = "network";

/// The network with its weights read across the lanes of a subgroup (what lavapipe needs; see
/// [`crate::network_code::Shape`]).
pub const NETWORK_LANES: &str = "network_lanes";

/// The `lanes` network with its weights in textures (see [`crate::network_code::Shape`]).
pub const NETWORK_TEXTURES: &str = "network_textures";

/// The plain network in f16, its weights in storage buffers.
pub const NETWORK_HALF: &str = "network_half";

/// The `textures` network in f16.
pub const NETWORK_TEXTURES_HALF: &str = "network_textures_half";

/// The modules generated here rather than read from `shaders/`.
pub const GENERATED: [&str; 6] = [
    NETWORK_LAYOUT,
    NETWORK,
    NETWORK_LANES,
    NETWORK_TEXTURES,
    NETWORK_HALF,
    NETWORK_TEXTURES_HALF,
];

/// Every WGSL file of `shaders/`, by stem.
pub const FILES: &[(&str, &str)] = &[
    ("camera", include_str!("../../../shaders/camera.wgsl")),
    ("common", include_str!("../../../shaders/common.wgsl")),
    (
        "density_mips",
        include_str!("../../../shaders/density_mips.wgsl"),
    ),
    (
        "descriptor",
        include_str!("../../../shaders/descriptor.wgsl"),
    ),
    (
        "descriptor_exact",
        include_str!("../../../shaders/descriptor_exact.wgsl"),
    ),
    (
        "descriptor_filtered",
        include_str!("../../../shaders/descriptor_filtered.wgsl"),
    ),
    (
        "descriptor_gather",
        include_str!("../../../shaders/descriptor_gather.wgsl"),
    ),
    (
        "directions",
        include_str!("../../../shaders/directions.wgsl"),
    ),
    (
        "dispatch_args",
        include_str!("../../../shaders/dispatch_args.wgsl"),
    ),
    (
        "first_collisions",
        include_str!("../../../shaders/first_collisions.wgsl"),
    ),
    (
        "environment",
        include_str!("../../../shaders/environment.wgsl"),
    ),
    ("fma_peak", include_str!("../../../shaders/fma_peak.wgsl")),
    (
        "label_walks",
        include_str!("../../../shaders/label_walks.wgsl"),
    ),
    (
        "light_slots",
        include_str!("../../../shaders/light_slots.wgsl"),
    ),
    ("medium", include_str!("../../../shaders/medium.wgsl")),
    (
        "mrpnn_frame",
        include_str!("../../../shaders/mrpnn_frame.wgsl"),
    ),
    (
        "mrpnn_resolve",
        include_str!("../../../shaders/mrpnn_resolve.wgsl"),
    ),
    (
        "mrpnn_track",
        include_str!("../../../shaders/mrpnn_track.wgsl"),
    ),
    (
        "network_pass",
        include_str!("../../../shaders/network_pass.wgsl"),
    ),
    (
        "path_trace",
        include_str!("../../../shaders/path_trace.wgsl"),
    ),
    ("phase_lut", include_str!("../../../shaders/phase_lut.wgsl")),
    ("random", include_str!("../../../shaders/random.wgsl")),
    ("tonemap", include_str!("../../../shaders/tonemap.wgsl")),
    (
        "transmittance_fields",
        include_str!("../../../shaders/transmittance_fields.wgsl"),
    ),
];

/// A shader error at a place in a module's own file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderError {
    /// Where: `shaders/NAME.wgsl` (or the generated module's name).
    pub file: String,
    /// 1-based line in that file (0: the error has no location).
    pub line: u32,
    /// 1-based column (0: unknown).
    pub column: u32,
    /// What is wrong, with any further labelled places as `file:line: label` lines.
    pub message: String,
}

impl fmt::Display for ShaderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.column) {
            (0, _) => write!(f, "{}: {}", self.file, self.message),
            (l, 0) => write!(f, "{}:{l}: {}", self.file, self.message),
            (l, c) => write!(f, "{}:{l}:{c}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for ShaderError {}

/// One module's lines in the composed text.
#[derive(Clone, Debug)]
struct Segment {
    module: String,
    /// 0-based first line in the composed text.
    first_line: usize,
    lines: usize,
}

/// A file joined with its imports: plain WGSL, and the map back to each module's lines.
#[derive(Clone, Debug)]
pub struct Composed {
    /// The root module's name.
    pub root: String,
    /// The WGSL text wgpu and naga compile.
    pub text: String,
    segments: Vec<Segment>,
}

fn file_label(module: &str) -> String {
    if GENERATED.contains(&module) {
        format!("{module} (generated from crates/nn by crates/render/src/shader.rs)")
    } else {
        format!("shaders/{module}.wgsl")
    }
}

fn module_source(name: &str) -> Option<String> {
    if name == NETWORK_LAYOUT {
        return Some(network_layout());
    }
    if let Some(shape) = crate::network_code::Shape::of_module(name) {
        return Some(crate::network_code::network_module(shape));
    }
    FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| s.to_string())
}

/// The names a module imports, with the 1-based line of each `#import`.
fn imports(source: &str) -> Vec<(String, u32)> {
    source
        .lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let rest = l.trim_start().strip_prefix("#import")?;
            Some((rest.trim().to_string(), i as u32 + 1))
        })
        .collect()
}

/// Joins `root` (a file stem) and its imports, dependencies first, each module once.
pub fn compose(root: &str) -> Result<Composed, ShaderError> {
    compose_with(root, &[])
}

/// [`compose`] with `aliases`: `(import, module)` pairs, each `#import import` resolving to
/// `module` instead (e.g. `("network", NETWORK_LANES)`). `enable` directives of any module go
/// first, as WGSL requires.
pub fn compose_with(root: &str, aliases: &[(&str, &str)]) -> Result<Composed, ShaderError> {
    let mut order = Vec::new();
    visit(root, aliases, &mut Vec::new(), &mut order, None)?;
    let is_enable = |l: &str| l.trim_start().starts_with("enable ");
    let mut enables: Vec<String> = Vec::new();
    for (_, source) in &order {
        for l in source.lines().filter(|l| is_enable(l)) {
            if !enables.iter().any(|e| e == l.trim()) {
                enables.push(l.trim().to_string());
            }
        }
    }
    let mut text: String = enables.iter().map(|e| format!("{e}\n")).collect();
    let mut segments = Vec::new();
    let mut line = enables.len();
    for (name, source) in order {
        // `#import` and `enable` lines become comments, so that every module keeps its own
        // line numbers.
        let body: String = source
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("#import") || is_enable(l) {
                    format!("// {l}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let lines = body.lines().count();
        segments.push(Segment {
            module: name,
            first_line: line,
            lines,
        });
        line += lines;
        text.push_str(&body);
    }
    Ok(Composed {
        root: root.to_string(),
        text,
        segments,
    })
}

fn visit(
    name: &str,
    aliases: &[(&str, &str)],
    stack: &mut Vec<String>,
    order: &mut Vec<(String, String)>,
    from: Option<(&str, u32)>,
) -> Result<(), ShaderError> {
    if order.iter().any(|(n, _)| n == name) {
        return Ok(());
    }
    let at = |message: String| match from {
        Some((file, line)) => ShaderError {
            file: file_label(file),
            line,
            column: 0,
            message,
        },
        None => ShaderError {
            file: file_label(name),
            line: 0,
            column: 0,
            message,
        },
    };
    if stack.iter().any(|n| n == name) {
        return Err(at(format!(
            "import cycle: {} -> {name}",
            stack.join(" -> ")
        )));
    }
    let source = module_source(name).ok_or_else(|| {
        at(format!(
            "unknown module {name:?} (a shaders/*.wgsl stem or one of {GENERATED:?})"
        ))
    })?;
    stack.push(name.to_string());
    for (dep, line) in imports(&source) {
        let dep = aliases
            .iter()
            .find(|(a, _)| *a == dep)
            .map(|(_, m)| m.to_string())
            .unwrap_or(dep);
        visit(&dep, aliases, stack, order, Some((name, line)))?;
    }
    stack.pop();
    order.push((name.to_string(), source));
    Ok(())
}

impl Composed {
    /// The module and 1-based line of a 1-based line of the composed text.
    fn locate(&self, line: u32) -> (String, u32) {
        let l = line.saturating_sub(1) as usize;
        for s in &self.segments {
            if l >= s.first_line && l < s.first_line + s.lines {
                return (file_label(&s.module), (l - s.first_line) as u32 + 1);
            }
        }
        (file_label(&self.root), 0)
    }

    fn error_at(&self, loc: Option<naga::SourceLocation>, message: String) -> ShaderError {
        match loc {
            Some(loc) => {
                let (file, line) = self.locate(loc.line_number);
                ShaderError {
                    file,
                    line,
                    column: loc.line_position,
                    message,
                }
            }
            None => ShaderError {
                file: file_label(&self.root),
                line: 0,
                column: 0,
                message,
            },
        }
    }

    fn labelled(&self, spans: impl Iterator<Item = (naga::Span, String)>) -> String {
        let mut out = String::new();
        for (span, label) in spans {
            if label.is_empty() || !span.is_defined() {
                continue;
            }
            let (file, line) = self.locate(span.location(&self.text).line_number);
            out.push_str(&format!("\n  {file}:{line}: {label}"));
        }
        out
    }

    /// The capabilities the text needs: subgroups where it uses them (naga 30 takes subgroup
    /// operations without WGSL's `enable subgroups;`), f16 where it enables it, else none
    /// (plain WebGPU).
    pub fn capabilities(&self) -> naga::valid::Capabilities {
        let mut c = naga::valid::Capabilities::empty();
        if self.text.contains("subgroup") {
            c |= naga::valid::Capabilities::SUBGROUP;
        }
        if self.text.lines().any(|l| l.trim() == "enable f16;") {
            c |= naga::valid::Capabilities::SHADER_FLOAT16;
        }
        c
    }

    /// Parses and validates the composed text with naga (`capabilities`: what the device may
    /// use, e.g. `Capabilities::empty()` for plain WebGPU).
    pub fn validate(
        &self,
        capabilities: naga::valid::Capabilities,
    ) -> Result<(naga::Module, naga::valid::ModuleInfo), ShaderError> {
        let module = naga::front::wgsl::parse_str(&self.text).map_err(|e| {
            let labels = self.labelled(e.labels().map(|(s, l)| (s, l.to_string())));
            self.error_at(e.location(&self.text), format!("{}{labels}", e.message()))
        })?;
        let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities)
            .validate(&module)
            .map_err(|e| {
                let labels = self.labelled(e.spans().cloned());
                let mut message = e.to_string();
                let mut source = std::error::Error::source(&e);
                while let Some(s) = source {
                    message.push_str(&format!(": {s}"));
                    source = s.source();
                }
                self.error_at(e.location(&self.text), format!("{message}{labels}"))
            })?;
        Ok((module, info))
    }
}

/// The generated module [`NETWORK_LAYOUT`]: the sizes of the descriptor, of its records and of
/// the phase LUT, and the network's subgroup width, written from `mrpnn_nn`, [`crate::passes::RECORD_STRIDE`] and
/// [`crate::network_code::LANES`], so that none is typed twice.
pub fn network_layout() -> String {
    format!(
        "// The descriptor's sizes, generated by crates/render/src/shader.rs from crates/nn:\n\
         // change them there, never here.\n\n\
         const POINTS: u32 = {}u;\n\
         const FEATURES: u32 = {}u;\n\
         const RECORD_STRIDE: u32 = {}u;\n\
         // Lanes of a subgroup the network's `lanes` shape reads its weights across.\n\
         const LANES: u32 = {}u;\n\
         // The records texture: RECORD_VEC4S texels a record, RECORDS_PER_ROW records a row.\n\
         const RECORD_VEC4S: u32 = {}u;\n\
         const RECORDS_PER_ROW: u32 = {}u;\n\
         // Texels per side of the phase LUT (crates/render/src/sizes.rs).\n\
         const PHASE_LUT_TEXELS: u32 = {}u;\n\
         fn record_texel(q: u32, i: u32) -> vec2<u32> {{\n\
         \x20   return vec2<u32>((q % RECORDS_PER_ROW) * RECORD_VEC4S + i, q / RECORDS_PER_ROW);\n\
         }}\n",
        mrpnn_nn::POINTS,
        mrpnn_nn::FEATURES,
        crate::passes::RECORD_STRIDE,
        crate::network_code::LANES,
        crate::passes::queue::RECORD_VEC4S,
        crate::passes::queue::RECORDS_PER_ROW,
        crate::sizes::PHASE_LUT_RESOLUTION
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_modules() -> Vec<String> {
        FILES
            .iter()
            .map(|(n, _)| n.to_string())
            .chain(GENERATED.map(String::from))
            .collect()
    }

    /// Every module, composed with its imports, parses and validates on its own, without a GPU.
    #[test]
    fn every_module_validates_on_its_own() {
        for name in all_modules() {
            let composed = compose(&name).unwrap_or_else(|e| panic!("{e}"));
            composed
                .validate(composed.capabilities())
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }

    /// Errors name the file and line where they are, not a line of the joined text.
    #[test]
    fn errors_point_into_the_file() {
        let composed = compose("path_trace").unwrap();
        // Break a line of medium.wgsl inside the composed text.
        let broken = composed.text.replacen(
            "fn density_at(p: vec3<f32>) -> f32 {",
            "fn density_at(p: vec3<f32>) -> f32 { let x: u32 = 1.0f;",
            1,
        );
        let c = Composed {
            text: broken,
            ..composed
        };
        let e = c.validate(naga::valid::Capabilities::empty()).unwrap_err();
        let line = FILES
            .iter()
            .find(|(n, _)| *n == "medium")
            .unwrap()
            .1
            .lines()
            .position(|l| l.starts_with("fn density_at"))
            .unwrap() as u32
            + 1;
        assert_eq!(
            (e.file.as_str(), e.line),
            ("shaders/medium.wgsl", line),
            "{e}"
        );
        let mut order = Vec::new();
        let unknown = visit(
            "nosuch",
            &[],
            &mut Vec::new(),
            &mut order,
            Some(("medium", 3)),
        )
        .unwrap_err();
        assert_eq!(
            (unknown.file.as_str(), unknown.line),
            ("shaders/medium.wgsl", 3)
        );
        assert!(
            unknown.message.contains("unknown module \"nosuch\""),
            "{unknown}"
        );
    }

    /// f32 everywhere: no float literal without its `f` suffix (e.g. `1.0` instead of `1.0f`);
    /// `h` (f16) only in a module that enables f16.
    #[test]
    fn float_literals_are_f32() {
        let untyped = |line: &str, f16: bool| {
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
                    let float_suffix = suffix == Some(b'f') || f16 && suffix == Some(b'h');
                    if (lit.contains('.') || lit.contains('e')) && !float_suffix {
                        return Some(lit.to_string());
                    }
                    if !lit.contains('.')
                        && !lit.contains('e')
                        && !matches!(suffix, Some(b'u' | b'i'))
                        && !float_suffix
                    {
                        return Some(lit.to_string());
                    }
                } else {
                    i += 1;
                }
            }
            None
        };
        for name in all_modules() {
            let src = module_source(&name).unwrap();
            let f16 = src.lines().any(|l| l.trim() == "enable f16;");
            for (n, line) in src.lines().enumerate() {
                let code = line.split("//").next().unwrap();
                if code.trim_start().starts_with('@') || code.trim_start().starts_with('#') {
                    continue; // attributes (@binding(0)) and imports
                }
                if let Some(lit) = untyped(code, f16) {
                    panic!(
                        "{}:{}: untyped literal {lit:?} in `{}`",
                        file_label(&name),
                        n + 1,
                        line.trim()
                    );
                }
            }
        }
    }
}
