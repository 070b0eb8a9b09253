//! WGSL modules with imports. A module begins with `#import NAME` lines, one per module it
//! uses; [`compose`] joins a module and everything it imports, transitively, each module once
//! and dependencies first, and keeps a line map, so that every parse or validation error names
//! the file and line it is in ([`ShaderError`]). Where modules come from is the caller's
//! [`Sources`] (the crate's is [`crate::wgsl`]): this composer knows no pass.
//!
//! Why a resolver of our own rather than naga_oil or WESL: an import here is the textual
//! include of a whole file, which is all the shaders need (no namespaces, no conditional
//! compilation); the composed text is plain WGSL with the names as written, so wgpu compiles it
//! exactly as it compiled the hand-joined text before (the same SPIR-V, the same images), naga
//! and driver messages show real names rather than mangled ones, and no dependency is added.

use std::fmt;

/// Where the composer finds modules.
pub trait Sources {
    /// The text of module `name`, if there is one.
    fn source(&self, name: &str) -> Option<String>;
    /// How errors name module `name` (e.g. its file's path).
    fn file_label(&self, name: &str) -> String;
    /// What an unknown module's error lists as the known ones.
    fn known(&self) -> String;
}

/// A shader error at a place in a module's own file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderError {
    /// Where: the file (a path under `shaders/`, or a generated module's name).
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
    /// How errors name the module.
    file: String,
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
    root_file: String,
    segments: Vec<Segment>,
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

/// Joins `root` and its imports from `sources`, dependencies first, each module once;
/// `aliases` are `(import, module)` pairs, each `#import import` resolving to `module` instead
/// (e.g. the network shape a kernel is compiled with). `enable` directives of any module go
/// first, as WGSL requires.
pub fn compose(
    sources: &dyn Sources,
    root: &str,
    aliases: &[(&str, &str)],
) -> Result<Composed, ShaderError> {
    let mut order = Vec::new();
    visit(sources, root, aliases, &mut Vec::new(), &mut order, None)?;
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
            file: sources.file_label(&name),
            first_line: line,
            lines,
        });
        line += lines;
        text.push_str(&body);
    }
    Ok(Composed {
        root: root.to_string(),
        text,
        root_file: sources.file_label(root),
        segments,
    })
}

fn visit(
    sources: &dyn Sources,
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
            file: sources.file_label(file),
            line,
            column: 0,
            message,
        },
        None => ShaderError {
            file: sources.file_label(name),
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
    let source = sources.source(name).ok_or_else(|| {
        at(format!(
            "unknown module {name:?} (one of {})",
            sources.known()
        ))
    })?;
    stack.push(name.to_string());
    for (dep, line) in imports(&source) {
        let dep = aliases
            .iter()
            .find(|(a, _)| *a == dep)
            .map(|(_, m)| m.to_string())
            .unwrap_or(dep);
        visit(sources, &dep, aliases, stack, order, Some((name, line)))?;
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
                return (s.file.clone(), (l - s.first_line) as u32 + 1);
            }
        }
        (self.root_file.clone(), 0)
    }

    /// How errors name the root module (e.g. `shaders/mrpnn/track.wgsl`).
    pub fn label(&self) -> String {
        self.root_file.clone()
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
                file: self.root_file.clone(),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Modules given as (name, text) pairs, labelled by name.
    struct InMemory<'a>(&'a [(&'a str, &'a str)]);

    impl Sources for InMemory<'_> {
        fn source(&self, name: &str) -> Option<String> {
            self.0
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, s)| s.to_string())
        }

        fn file_label(&self, name: &str) -> String {
            name.to_string()
        }

        fn known(&self) -> String {
            format!("{:?}", self.0.iter().map(|(n, _)| *n).collect::<Vec<_>>())
        }
    }

    const MODULES: [(&str, &str); 3] = [
        (
            "a",
            "#import b\n#import c\nfn a() -> f32 { return b() + c(); }\n",
        ),
        ("b", "#import c\nfn b() -> f32 { return c(); }\n"),
        ("c", "enable f16;\nfn c() -> f32 {\n    return 1.0f;\n}\n"),
    ];

    /// Dependencies come first, each module once, `enable` lines at the top.
    #[test]
    fn imports_are_joined_once_in_order() {
        let c = compose(&InMemory(&MODULES), "a", &[]).unwrap();
        let defs: Vec<usize> = ["fn c()", "fn b()", "fn a()"]
            .iter()
            .map(|f| c.text.find(f).unwrap())
            .collect();
        assert!(defs.windows(2).all(|w| w[0] < w[1]), "{}", c.text);
        assert_eq!(c.text.matches("fn c()").count(), 1);
        assert!(c.text.starts_with("enable f16;\n"), "{}", c.text);
    }

    /// Errors name the module and line where they are, not a line of the joined text; an
    /// unknown import names the line that imports it; a cycle is refused.
    #[test]
    fn errors_point_into_the_module() {
        let broken = [
            ("a", "#import c\nfn a() -> f32 { return c(); }\n"),
            (
                "c",
                "fn c() -> f32 {\n    let x: u32 = 1.0f;\n    return 1.0f;\n}\n",
            ),
        ];
        let c = compose(&InMemory(&broken), "a", &[]).unwrap();
        let e = c.validate(naga::valid::Capabilities::empty()).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("c", 2), "{e}");
        let unknown = compose(&InMemory(&[("a", "\n#import nosuch\n")]), "a", &[]).unwrap_err();
        assert_eq!((unknown.file.as_str(), unknown.line), ("a", 2), "{unknown}");
        assert!(
            unknown.message.contains("unknown module \"nosuch\""),
            "{unknown}"
        );
        let cycle = compose(
            &InMemory(&[("a", "#import b\n"), ("b", "#import a\n")]),
            "a",
            &[],
        );
        assert!(cycle.unwrap_err().message.contains("import cycle"));
    }
}
