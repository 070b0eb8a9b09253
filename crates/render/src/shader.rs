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

/// The module generated from `crates/nn`: stencil layer table, descriptor and record sizes,
/// tensor indices and widths of the network (see [`network_layout`]).
pub const NETWORK_LAYOUT: &str = "network_layout";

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
        "directions",
        include_str!("../../../shaders/directions.wgsl"),
    ),
    (
        "first_collisions",
        include_str!("../../../shaders/first_collisions.wgsl"),
    ),
    ("fma_peak", include_str!("../../../shaders/fma_peak.wgsl")),
    (
        "label_walks",
        include_str!("../../../shaders/label_walks.wgsl"),
    ),
    ("medium", include_str!("../../../shaders/medium.wgsl")),
    (
        "mrpnn_points",
        include_str!("../../../shaders/mrpnn_points.wgsl"),
    ),
    (
        "mrpnn_render",
        include_str!("../../../shaders/mrpnn_render.wgsl"),
    ),
    ("network", include_str!("../../../shaders/network.wgsl")),
    (
        "network_eval",
        include_str!("../../../shaders/network_eval.wgsl"),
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
    if module == NETWORK_LAYOUT {
        format!("{NETWORK_LAYOUT} (generated from crates/nn by crates/render/src/shader.rs)")
    } else {
        format!("shaders/{module}.wgsl")
    }
}

fn module_source(name: &str) -> Option<String> {
    if name == NETWORK_LAYOUT {
        return Some(network_layout());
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
    let mut order = Vec::new();
    visit(root, &mut Vec::new(), &mut order, None)?;
    let mut text = String::new();
    let mut segments = Vec::new();
    let mut line = 0;
    for (name, source) in order {
        // `#import` lines become comments so that every module keeps its own line numbers.
        let body: String = source
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("#import") {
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
            "unknown module {name:?} (a shaders/*.wgsl stem or {NETWORK_LAYOUT})"
        ))
    })?;
    stack.push(name.to_string());
    for (dep, line) in imports(&source) {
        visit(&dep, stack, order, Some((name, line)))?;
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

/// Index of the tensor called `name` in `layout` (panics if absent: a layout invariant).
fn tensor(layout: &[mrpnn_nn::TensorSpec], name: &str) -> usize {
    layout
        .iter()
        .position(|t| t.name == name)
        .unwrap_or_else(|| panic!("tensor {name} is not in crates/nn's layout"))
}

/// `(base, stride)` with `index(name(k)) = base + stride * k` for every k < count, checked.
fn affine(
    layout: &[mrpnn_nn::TensorSpec],
    count: usize,
    name: impl Fn(usize) -> String,
) -> (usize, usize) {
    let base = tensor(layout, &name(0));
    let stride = if count > 1 {
        tensor(layout, &name(1)) - base
    } else {
        0
    };
    for k in 0..count {
        assert_eq!(
            tensor(layout, &name(k)),
            base + stride * k,
            "{} is not at a constant stride in crates/nn's layout",
            name(k)
        );
    }
    (base, stride)
}

/// The generated module [`NETWORK_LAYOUT`]: every size and index of the network the shaders
/// need, written from `mrpnn_nn` (the stencil of `stencil.json` and the tensor layout), so that
/// none is typed twice.
pub fn network_layout() -> String {
    use mrpnn_nn::{HIGH_LAYERS, LAYERS, LOW_LAYERS, STREAMS};
    let layout = mrpnn_nn::layout();
    let stencil = mrpnn_nn::Stencil::mrpnn();
    let starts = stencil.layer_starts();
    let rows = |name: &str| layout[tensor(&layout, name)].rows;
    let cols = |name: &str| layout[tensor(&layout, name)].cols;
    let low_blocks = LOW_LAYERS + 1;
    let high_blocks = HIGH_LAYERS + 1;
    let stream_width = layout
        .iter()
        .filter(|t| t.name.contains(".block") && !t.bias)
        .map(|t| t.cols.max(t.rows))
        .max()
        .expect("blocks exist");
    let max_width = layout
        .iter()
        .map(|t| t.cols.max(t.rows))
        .max()
        .expect("tensors exist");
    let reduce_layers = layout
        .iter()
        .filter(|t| t.name.starts_with("albedo.reduce") && !t.bias)
        .count();
    let res_blocks = layout
        .iter()
        .filter(|t| t.name.starts_with("albedo.res") && t.name.ends_with(".fca.weight"))
        .count();
    let mut w = String::new();
    let mut line = |s: String| {
        w.push_str(&s);
        w.push('\n');
    };
    line(
        "// The network's sizes and tensor indices, generated by crates/render/src/shader.rs from"
            .into(),
    );
    line("// crates/nn (stencil.json and layout.rs): change them there, never here.".into());
    line(String::new());
    line(format!("const POINTS: u32 = {}u;", mrpnn_nn::POINTS));
    line(format!("const FEATURES: u32 = {}u;", mrpnn_nn::FEATURES));
    line(format!(
        "const RECORD_STRIDE: u32 = {}u;",
        crate::passes::RECORD_STRIDE
    ));
    line(format!("const LAYERS: u32 = {LAYERS}u;"));
    line(format!("const LOW_LAYERS: u32 = {LOW_LAYERS}u;"));
    line(format!("const LOW_BLOCKS: u32 = {low_blocks}u;"));
    line(format!("const HIGH_BLOCKS: u32 = {high_blocks}u;"));
    line(format!(
        "const LOW_OUT: u32 = {}u;",
        rows(&format!(
            "low.{}.block{}.weight",
            STREAMS[0],
            low_blocks - 1
        ))
    ));
    line(format!(
        "const HIGH_OUT: u32 = {}u;",
        rows(&format!(
            "high.{}.block{}.weight",
            STREAMS[0],
            high_blocks - 1
        ))
    ));
    line(format!("const STREAM_WIDTH: u32 = {stream_width}u;"));
    line(format!(
        "const FEATURE_WIDTH: u32 = {}u;",
        mrpnn_nn::FEATURE_WIDTH
    ));
    line(format!(
        "const POOL_WIDTH: u32 = {}u;",
        cols("albedo.se.fc1.weight")
    ));
    line(format!(
        "const ALBEDO_SE_HIDDEN: u32 = {}u;",
        rows("albedo.se.fc1.weight")
    ));
    line(format!(
        "const EMBED_WIDTH: u32 = {}u;",
        rows("albedo.embed.weight")
    ));
    line(format!(
        "const RES_WIDTH: u32 = {}u;",
        rows("albedo.res0.fca.weight")
    ));
    line(format!("const MAX_WIDTH: u32 = {max_width}u;"));
    line(format!("const REDUCE_LAYERS: u32 = {reduce_layers}u;"));
    line(format!("const RES_BLOCKS: u32 = {res_blocks}u;"));
    line(String::new());
    line("// First point of stencil layer k (k = LAYERS: the total).".into());
    line("fn layer_start(k: u32) -> u32 {".into());
    line("    switch (k) {".into());
    for (k, s) in starts.iter().enumerate() {
        line(format!("        case {k}u: {{ return {s}u; }}"));
    }
    line(format!(
        "        default: {{ return {}u; }}",
        starts[LAYERS]
    ));
    line("    }".into());
    line("}".into());
    line("fn layer_size(k: u32) -> u32 {".into());
    line("    return layer_start(k + 1u) - layer_start(k);".into());
    line("}".into());
    line(String::new());
    line(
        "// Tensor indices in crates/nn's layout order (weights; a bias follows its weight)."
            .into(),
    );
    let mut f1 = |fname: &str, (base, stride): (usize, usize)| {
        line(format!(
            "fn {fname}(k: u32) -> u32 {{ return {base}u + {stride}u * k; }}"
        ));
    };
    f1(
        "t_low_se",
        affine(&layout, LOW_LAYERS, |k| format!("low.se{k}.fc1.weight")),
    );
    f1(
        "t_high_se",
        affine(&layout, HIGH_LAYERS, |k| format!("high.se{k}.fc1.weight")),
    );
    f1(
        "t_reduce",
        affine(&layout, reduce_layers, |k| {
            format!("albedo.reduce{k}.weight")
        }),
    );
    f1(
        "t_res_a",
        affine(&layout, res_blocks, |k| format!("albedo.res{k}.fca.weight")),
    );
    f1(
        "t_res_b",
        affine(&layout, res_blocks, |k| format!("albedo.res{k}.fcb.weight")),
    );
    for (fname, branch, blocks) in [
        ("t_low_block", "low", low_blocks),
        ("t_high_block", "high", high_blocks),
    ] {
        let (base, block_stride) = affine(&layout, blocks, |k| {
            format!("{branch}.{}.block{k}.weight", STREAMS[0])
        });
        let (_, stream_stride) = affine(&layout, STREAMS.len(), |s| {
            format!("{branch}.{}.block0.weight", STREAMS[s])
        });
        for (s, stream) in STREAMS.iter().enumerate() {
            affine(&layout, blocks, |k| {
                format!("{branch}.{stream}.block{k}.weight")
            });
            assert_eq!(
                tensor(&layout, &format!("{branch}.{stream}.block0.weight")),
                base + stream_stride * s
            );
        }
        line(format!(
            "fn {fname}(s: u32, k: u32) -> u32 {{ return {base}u + {stream_stride}u * s + {block_stride}u * k; }}"
        ));
    }
    for (cname, tname) in [
        ("T_EMBED", "albedo.embed.weight"),
        ("T_ALBEDO_SE_FC1", "albedo.se.fc1.weight"),
        ("T_ALBEDO_SE_FC2", "albedo.se.fc2.weight"),
        ("T_OUTPUT", "albedo.output.weight"),
    ] {
        line(format!("const {cname}: u32 = {}u;", tensor(&layout, tname)));
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_modules() -> Vec<String> {
        FILES
            .iter()
            .map(|(n, _)| n.to_string())
            .chain([NETWORK_LAYOUT.to_string()])
            .collect()
    }

    /// Every module, composed with its imports, parses and validates on its own, without a GPU.
    #[test]
    fn every_module_validates_on_its_own() {
        for name in all_modules() {
            let composed = compose(&name).unwrap_or_else(|e| panic!("{e}"));
            composed
                .validate(naga::valid::Capabilities::empty())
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
        let unknown =
            visit("nosuch", &mut Vec::new(), &mut order, Some(("medium", 3))).unwrap_err();
        assert_eq!(
            (unknown.file.as_str(), unknown.line),
            ("shaders/medium.wgsl", 3)
        );
        assert!(
            unknown.message.contains("unknown module \"nosuch\""),
            "{unknown}"
        );
    }

    /// f32 everywhere: no float literal without its `f` suffix (e.g. `1.0` instead of `1.0f`).
    #[test]
    fn float_literals_are_f32() {
        let untyped = |line: &str| {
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
        for name in all_modules() {
            let src = module_source(&name).unwrap();
            for (n, line) in src.lines().enumerate() {
                let code = line.split("//").next().unwrap();
                if code.trim_start().starts_with('@') || code.trim_start().starts_with('#') {
                    continue; // attributes (@binding(0)) and imports
                }
                if let Some(lit) = untyped(code) {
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
