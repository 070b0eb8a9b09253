//! The contracts between the host and the shaders, checked without a GPU: every bind group
//! against the bindings its module declares (names, types, binding numbers), every struct that
//! crosses to the GPU against its WGSL twin, and every file and item a comment points to.

use crate::gpu::bind::{Bindings, GroupLayout, check_bindings, declared_bindings};
use crate::gpu::gpu_struct::{GpuStruct, check};
use crate::wgsl;
use std::path::{Path, PathBuf};

/// Every bind group of the crate.
fn layouts() -> Vec<&'static GroupLayout> {
    use crate::mrpnn::network::{
        NetworkPassBindings, StorageWeights, TextureWeights, UniformWeights,
    };
    vec![
        crate::shared::medium::MediumBindings::layout(),
        crate::shared::lights::LightsBindings::layout(),
        crate::shared::filter_probe::FilterProbeBindings::layout(),
        crate::features::density_mips::DensityMipsBindings::layout(),
        crate::features::transmittance_fields::FieldBindings::layout(),
        crate::features::transmittance_fields::ExtinctionBindings::layout(),
        crate::features::phase_lut::PhaseLutBindings::layout(),
        crate::mrpnn::stencil::FeaturesBindings::layout(),
        crate::mrpnn::descriptor::GatherBindings::layout(),
        UniformWeights::layout(),
        StorageWeights::layout(),
        TextureWeights::layout(),
        NetworkPassBindings::layout(),
        crate::mrpnn::frame::TrackBindings::layout(),
        crate::mrpnn::frame::ResolveBindings::layout(),
        crate::mrpnn::queue::ChunkArgsBindings::layout(),
        crate::reference::path_trace::PathTraceBindings::layout(),
        crate::labels::label_walks::LabelWalksBindings::layout(),
        crate::labels::label_walks::FirstCollisionsBindings::layout(),
        crate::display::tonemap::TonemapBindings::layout(),
        crate::bench::fma_peak::FmaBindings::layout(),
    ]
}

/// `layout` against the bindings its module declares.
fn check_layout(layout: &GroupLayout) -> Result<(), String> {
    check_text(
        layout,
        &wgsl::compose(layout.module)
            .map_err(|e| e.to_string())?
            .text,
    )
}

/// `layout` against the bindings WGSL `text` declares.
fn check_text(layout: &GroupLayout, text: &str) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(text).map_err(|e| e.emit_to_string(text))?;
    let declared = declared_bindings(&module)?;
    check_bindings(&declared, layout, layout.module)
}

/// The crate's `src/` and the repository's root.
fn roots() -> (PathBuf, PathBuf) {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    (manifest.join("src"), manifest.join("../.."))
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files_under(&path, ext, out);
        } else if path.extension().is_some_and(|e| e == ext) {
            out.push(path);
        }
    }
}

#[test]
fn every_bind_group_matches_its_shader() {
    let mut seen = std::collections::HashSet::new();
    for layout in layouts() {
        assert!(
            seen.insert((layout.module, layout.role)),
            "{layout:?} is listed twice"
        );
        check_layout(layout).unwrap_or_else(|e| panic!("{e}"));
    }
    // The list above holds every group the crate declares.
    let mut sources = Vec::new();
    files_under(&roots().0, "rs", &mut sources);
    let declared: usize = sources
        .iter()
        .map(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .filter(|l| l.trim() == "bind_group! {")
                .count()
        })
        .sum();
    assert_eq!(
        declared,
        layouts().len(),
        "a bind group is missing from layouts()"
    );
}

/// Two bindings of one type swapped, in the shader or in the Rust declaration, fail the check
/// (names are compared, not only types).
#[test]
fn a_swapped_pair_of_same_typed_bindings_is_caught() {
    use crate::mrpnn::frame::ResolveBindings;
    let layout = ResolveBindings::layout();
    let text = wgsl::compose(layout.module).unwrap().text;
    check_text(layout, &text).unwrap();
    // In the shader: params and chunk are both uniforms.
    let swapped = text
        .replace(
            "@binding(0) var<uniform> params",
            "@binding(9) var<uniform> params",
        )
        .replace(
            "@binding(1) var<uniform> chunk",
            "@binding(0) var<uniform> chunk",
        )
        .replace(
            "@binding(9) var<uniform> params",
            "@binding(1) var<uniform> params",
        );
    assert_ne!(swapped, text);
    let e = check_text(layout, &swapped).unwrap_err();
    assert!(
        e.contains("0: chunk (Uniform)") && e.contains("0: params (Uniform)"),
        "{e}"
    );
    // In the Rust declaration: query_count and queries are both read-only storage.
    crate::gpu::bind::bind_group! {
        /// The resolve pass's bindings with two fields swapped.
        struct Swapped in "mrpnn/resolve" as Pass {
            /// Swapped.
            params: Uniform,
            /// Swapped.
            chunk: Uniform,
            /// Swapped.
            queries: Storage,
            /// Swapped.
            query_count: Storage,
            /// Swapped.
            s_ms: Storage,
            /// Swapped.
            accum: StorageReadWrite,
        }
    }
    let e = check_layout(Swapped::layout()).unwrap_err();
    assert!(
        e.contains("2: query_count (Storage)") && e.contains("2: queries (Storage)"),
        "{e}"
    );
}

/// Every struct that crosses to the GPU has the size and member offsets naga gives its WGSL
/// twin.
#[test]
fn every_gpu_struct_matches_its_wgsl_twin() {
    fn twin<T: GpuStruct>() -> Result<(), String> {
        let composed = wgsl::compose(T::MODULE).map_err(|e| e.to_string())?;
        let (module, _) = composed
            .validate(composed.capabilities())
            .map_err(|e| e.to_string())?;
        check::<T>(&module)
    }
    use crate::{features, labels, mrpnn, shared};
    let results = [
        twin::<shared::medium::MediumParams>(),
        twin::<shared::camera::ViewUniform>(),
        twin::<shared::camera::LightingUniform>(),
        twin::<shared::lights::EnvParams>(),
        twin::<shared::lights::LightSlot>(),
        twin::<shared::lights::LightSlots>(),
        twin::<features::density_mips::ResampleParams>(),
        twin::<features::transmittance_fields::FieldParams>(),
        twin::<features::transmittance_fields::ExtinctionParams>(),
        twin::<features::phase_lut::PhaseLutParams>(),
        twin::<mrpnn::stencil::StencilPoint>(),
        twin::<mrpnn::descriptor::GatherParams>(),
        twin::<mrpnn::queue::PointQuery>(),
        twin::<mrpnn::queue::ChunkParams>(),
        twin::<mrpnn::queue::ArgsParams>(),
        twin::<mrpnn::network::NetworkParams>(),
        twin::<mrpnn::frame::FrameParams>(),
        twin::<crate::reference::path_trace::PathTraceParams>(),
        twin::<labels::label_walks::LabelParams>(),
        twin::<labels::label_walks::WalkQuery>(),
        twin::<labels::label_walks::CollisionParams>(),
        twin::<labels::label_walks::CollisionRay>(),
        twin::<crate::display::tonemap::TonemapParams>(),
        twin::<crate::bench::fma_peak::FmaParams>(),
    ];
    let errors: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

/// The struct check fails when the twins differ: here a Rust struct whose first two fields are
/// swapped against `View` in camera.wgsl.
#[test]
fn a_reordered_field_is_caught() {
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct Swapped {
        width: u32,
        origin: [f32; 3],
        forward: [f32; 3],
        height: u32,
        right: [f32; 3],
        jitter: u32,
        up: [f32; 3],
        seed: u32,
    }
    crate::gpu_struct!(
        Swapped,
        "shared/camera",
        "View",
        [width, origin, forward, height, right, jitter, up, seed]
    );
    let composed = wgsl::compose("shared/camera").unwrap();
    let (module, _) = composed.validate(composed.capabilities()).unwrap();
    let e = check::<Swapped>(&module).unwrap_err();
    assert!(
        e.contains("field 0: Rust width at byte 0 (4 bytes), WGSL origin at byte 0 (12 bytes)"),
        "{e}"
    );
}

/// A repository path a comment names: `crates/...`, `shaders/...`, `docs/...`, `training/...`.
fn paths_in(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for prefix in ["crates/", "shaders/", "docs/", "training/"] {
        let mut from = 0;
        while let Some(i) = text[from..].find(prefix) {
            let start = from + i;
            let before = text[..start].chars().next_back();
            let end = text[start..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || "/_.-".contains(c)))
                .map_or(text.len(), |e| start + e);
            let path = text[start..end].trim_end_matches('.');
            if before.is_none_or(|c| !(c.is_ascii_alphanumeric() || "/_.-".contains(c)))
                && path.contains('.')
            {
                out.push((start, path.to_string()));
            }
            from = end.max(start + 1);
        }
    }
    out.sort();
    out
}

/// The comment text of a file (WGSL and Rust: `//` to the line's end), one block per run of
/// comment lines.
fn comment_blocks(source: &str) -> Vec<String> {
    let mut blocks = vec![String::new()];
    for line in source.lines() {
        match line.find("//") {
            Some(i) if !line[..i].contains('"') => {
                let block = blocks.last_mut().unwrap();
                block.push_str(line[i..].trim_start_matches('/').trim_start_matches('!'));
                block.push('\n');
            }
            _ => {
                if !blocks.last().unwrap().is_empty() {
                    blocks.push(String::new());
                }
            }
        }
    }
    blocks
}

/// Every file a comment in `shaders/` or `crates/render/src` names exists, and every item in
/// backticks after a host file a WGSL comment names is in that file.
#[test]
fn every_pointer_in_a_comment_resolves() {
    let (src, repo) = roots();
    let mut files = Vec::new();
    files_under(&repo.join("shaders"), "wgsl", &mut files);
    let wgsl_files = files.len();
    files_under(&src, "rs", &mut files);
    let mut broken = Vec::new();
    for (n, file) in files.iter().enumerate() {
        let source = std::fs::read_to_string(file).unwrap();
        for block in comment_blocks(&source) {
            let paths = paths_in(&block);
            for (k, &(at, ref path)) in paths.iter().enumerate() {
                let target = repo.join(path);
                if !target.exists() {
                    broken.push(format!("{}: {path} does not exist", file.display()));
                    continue;
                }
                if n >= wgsl_files || !path.ends_with(".rs") {
                    continue;
                }
                // The items named after a host file (to the end of its sentence, or the next
                // path) are in it.
                let host = std::fs::read_to_string(&target).unwrap();
                let after = at + path.len();
                let next = paths.get(k + 1).map_or(block.len(), |(next, _)| *next);
                let sentence = block[after..]
                    .find(". ")
                    .or_else(|| block[after..].find(".\n"))
                    .map_or(block.len(), |e| after + e);
                let named = &block[after..next.min(sentence)];
                for item in named.split('`').skip(1).step_by(2) {
                    let last = item.rsplit("::").next().unwrap();
                    let is_ident = last.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                    let found = host
                        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                        .any(|w| w == last);
                    if is_ident && !found {
                        broken.push(format!("{}: `{item}` is not in {path}", file.display()));
                    }
                }
            }
        }
    }
    assert!(broken.is_empty(), "stale pointers:\n{}", broken.join("\n"));
    // The check can fail: a pointer to a file that is not there is found.
    assert_eq!(
        paths_in("see crates/render/src/nosuch.rs (`X`)."),
        [(4, "crates/render/src/nosuch.rs".to_string())]
    );
}

/// The crate's module graph (file imports file) has no cycle: read from every `use` and every
/// `crate::`/`super::` path outside test modules, names the crate root re-exports resolved to
/// the file that defines them.
#[test]
fn the_module_graph_has_no_cycle() {
    let edges = module_graph();
    assert!(edges.len() > 20, "too few imports found: {edges:?}");
    if let Some(cycle) = find_cycle(&edges) {
        panic!("module cycle: {}", cycle.join(" -> "));
    }
    // The check can fail: a graph with a cycle is refused.
    let cyclic: Vec<(String, String)> = vec![
        ("a".into(), "b".into()),
        ("b".into(), "c".into()),
        ("c".into(), "a".into()),
    ];
    assert!(find_cycle(&cyclic).is_some());
}

/// `path::{a, b::{c, d}}` as full paths.
fn expand_use(text: &str) -> Vec<String> {
    let text: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    fn expand(prefix: &str, s: &str, out: &mut Vec<String>) {
        let Some(open) = s.find('{') else {
            out.push(format!("{prefix}{s}"));
            return;
        };
        let Some(close) = s.rfind('}').filter(|&c| c > open) else {
            return; // not a path (a `use` in a string)
        };
        let head = format!("{prefix}{}", &s[..open]);
        let inner = &s[open + 1..close];
        let (mut depth, mut start) = (0, 0);
        for (i, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&head, &inner[start..i], out);
                    start = i + 1;
                }
                _ => {}
            }
        }
        if start < inner.len() {
            expand(&head, &inner[start..], out);
        }
    }
    let mut out = Vec::new();
    expand("", &text, &mut out);
    out.into_iter()
        .map(|p| p.split(" as ").next().unwrap().to_string())
        .collect()
}

/// Edges (file, file) of the crate's imports, by module path ("" is the crate root).
fn module_graph() -> Vec<(String, String)> {
    let src = roots().0;
    let mut files = Vec::new();
    files_under(&src, "rs", &mut files);
    let module_of = |file: &Path| {
        let rel = file.strip_prefix(&src).unwrap().with_extension("");
        let rel = rel.to_string_lossy().replace('/', "::");
        let rel = rel.trim_end_matches("::mod").to_string();
        if rel == "lib" { String::new() } else { rel }
    };
    let modules: Vec<String> = files.iter().map(|f| module_of(f)).collect();
    let source = |f: &Path| {
        let text = std::fs::read_to_string(f).unwrap();
        // Code only: no comments, nothing from the tests module on.
        let code: Vec<&str> = text
            .lines()
            .take_while(|l| !l.trim().starts_with("mod tests"))
            .map(|l| l.split("//").next().unwrap())
            .collect();
        code.join("\n")
    };
    let uses = |code: &str| -> Vec<String> {
        let mut out = Vec::new();
        for (i, _) in code.match_indices("use ") {
            let before = code[..i].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let end = code[i..].find(';').map_or(code.len(), |e| i + e);
            out.extend(expand_use(&code[i + 4..end]));
        }
        for prefix in ["crate::", "super::"] {
            for (i, _) in code.match_indices(prefix) {
                let before = code[..i].chars().next_back();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let end = code[i..]
                    .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                    .map_or(code.len(), |e| i + e);
                out.push(code[i..end].to_string());
            }
        }
        out
    };
    // The root's re-exports: name -> the path it re-exports.
    let lib = src.join("lib.rs");
    let reexports: Vec<(String, String)> = uses(&source(&lib))
        .into_iter()
        .filter_map(|p| Some((p.rsplit("::").next()?.to_string(), p)))
        .collect();
    let resolve = |from: &str, path: &str| -> Option<String> {
        let segments: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
        let mut base: Vec<String> = if from.is_empty() {
            Vec::new()
        } else {
            from.split("::").map(String::from).collect()
        };
        let rest: Vec<&str> = match segments.first().copied() {
            Some("crate") => {
                base.clear();
                segments[1..].to_vec()
            }
            Some("super") => {
                base.pop();
                segments[1..].to_vec()
            }
            Some("self") => segments[1..].to_vec(),
            Some(first) => {
                let child = [base.clone(), vec![first.to_string()]].concat().join("::");
                if !modules.contains(&child) {
                    return None; // another crate
                }
                segments
            }
            None => return None,
        };
        let mut full: Vec<String> = base;
        full.extend(rest.iter().map(|s| s.to_string()));
        // The longest prefix that is a module; the root's names through its re-exports.
        for n in (1..=full.len()).rev() {
            let m = full[..n].join("::");
            if modules.contains(&m) {
                return Some(m);
            }
        }
        let name = full.first()?;
        let (_, target) = reexports.iter().find(|(n, _)| n == name)?;
        let target = target.trim_start_matches("crate::");
        let t: Vec<&str> = target.split("::").collect();
        (1..=t.len())
            .rev()
            .map(|n| t[..n].join("::"))
            .find(|m| modules.contains(m))
    };
    let mut edges = Vec::new();
    for (file, module) in files.iter().zip(&modules) {
        if module.is_empty() || module == "contracts" {
            continue;
        }
        for path in uses(&source(file)) {
            if let Some(to) = resolve(module, &path)
                && &to != module
                && !to.is_empty()
                && !edges.contains(&(module.clone(), to.clone()))
            {
                edges.push((module.clone(), to));
            }
        }
    }
    edges
}

/// A cycle of `edges`, if there is one.
fn find_cycle(edges: &[(String, String)]) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        edges: &[(String, String)],
        stack: &mut Vec<String>,
        done: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            let mut cycle = stack[i..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.iter().any(|d| d == n) {
            return None;
        }
        stack.push(n.to_string());
        for (_, to) in edges.iter().filter(|(from, _)| from == n) {
            if let Some(c) = visit(to, edges, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.push(n.to_string());
        None
    }
    let (mut stack, mut done) = (Vec::new(), Vec::new());
    edges
        .iter()
        .find_map(|(from, _)| visit(from, edges, &mut stack, &mut done))
}
