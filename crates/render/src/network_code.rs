//! The network of algorithm.md section 5 as generated WGSL (the module `network`), shaped for
//! how GPUs and lavapipe run it: the weights in uniform buffers (the constant cache on GPUs;
//! on lavapipe a uniform read is one broadcast for all SIMD lanes, a storage read one load per
//! lane), the activations in named `vec4` registers (never in arrays indexed at run time), and
//! each layer's code specialised to its shape, as a loop over its output rows in blocks of four
//! (so that the code stays small and lavapipe's JIT takes seconds, not minutes) with the block
//! outputs rotated through registers. Everything comes from `mrpnn_nn::layout()` and the
//! stencil: no size is typed here.
//!
//! The weights are packed into [`WEIGHT_BINDINGS`] uniform buffers of at most 64 KiB
//! ([`WeightPacking`]); each group of tensors that one piece of code reads (the 27 low-frequency
//! blocks, the 12 residual layers, ...) lives in one buffer, in layout order, so that a loop over
//! streams or blocks steps through it at a constant stride.

use mrpnn_nn::{HIGH_LAYERS, LAYERS, LOW_LAYERS, POINTS, STREAMS, TensorSpec, Weights};
use std::collections::HashMap;
use std::fmt::Write as _;

/// Uniform buffers the weights are packed into (group 2, bindings 0..).
pub const WEIGHT_BINDINGS: usize = 4;

/// The most `vec4`s of f32 one uniform binding holds (64 KiB, the WebGPU default limit).
pub const BINDING_VEC4S: usize = 4096;

/// Where every tensor lives: binding and offset in `vec4`s, rows padded to whole `vec4`s.
#[derive(Clone, Debug)]
pub struct WeightPacking {
    /// `vec4`s used in each binding.
    pub sizes: [usize; WEIGHT_BINDINGS],
    place: HashMap<String, (usize, usize)>,
}

/// `vec4`s a tensor takes: rows of `ceil(cols / 4)` (a bias: `ceil(rows / 4)`).
fn vec4s(t: &TensorSpec) -> usize {
    if t.bias {
        t.rows.div_ceil(4)
    } else {
        t.rows * t.cols.div_ceil(4)
    }
}

/// The code site (group of tensors one piece of generated code reads) of a tensor.
fn code_site(t: &TensorSpec) -> String {
    if t.bias {
        return "biases".into();
    }
    let n = &t.name;
    for (prefix, site) in [
        ("low.se", "se.fc"),
        ("high.se", "se.fc"),
        ("albedo.res", "albedo.res"),
    ] {
        if n.starts_with(prefix) {
            return if prefix.ends_with(".se") {
                format!("{site}{}", &n[n.len() - 8..n.len() - 7])
            } else {
                site.into()
            };
        }
    }
    if n.starts_with("low.") {
        return "low.blocks".into();
    }
    if n.starts_with("high.") {
        return "high.blocks".into();
    }
    n.trim_end_matches(".weight").to_string()
}

/// The tensors whose f16 rounding residual is packed too (`NAME.lo`, see [`packed_layout`]):
/// the output layer. Its 16 weights sum activations into `yhat` with much cancellation, so
/// rounding them to f16 alone made images 2.3% brighter (model-side, 64^2); as `hi + lo` pairs
/// of f16 they keep about 22 bits.
const SPLIT_IN_F16: [&str; 2] = ["albedo.output.weight", "albedo.output.bias"];

/// crates/nn's layout plus the residual tensors of [`SPLIT_IN_F16`].
fn packed_layout() -> Vec<TensorSpec> {
    let mut layout = mrpnn_nn::layout();
    for name in SPLIT_IN_F16 {
        let t = layout
            .iter()
            .find(|t| t.name == name)
            .unwrap_or_else(|| panic!("{name}"))
            .clone();
        layout.push(TensorSpec {
            name: format!("{name}.lo"),
            ..t
        });
    }
    layout
}

impl WeightPacking {
    /// The packing of crates/nn's layout: code sites first-fit by decreasing size.
    pub fn new() -> WeightPacking {
        let layout = packed_layout();
        let mut sites: Vec<(String, Vec<&TensorSpec>)> = Vec::new();
        for t in &layout {
            let s = code_site(t);
            match sites.iter_mut().find(|(n, _)| *n == s) {
                Some((_, v)) => v.push(t),
                None => sites.push((s, vec![t])),
            }
        }
        let size = |v: &Vec<&TensorSpec>| v.iter().map(|t| vec4s(t)).sum::<usize>();
        sites.sort_by_key(|(_, v)| std::cmp::Reverse(size(v)));
        let mut sizes = [0usize; WEIGHT_BINDINGS];
        let mut place = HashMap::new();
        for (name, tensors) in &sites {
            let need = size(tensors);
            let b = (0..WEIGHT_BINDINGS)
                .find(|&b| sizes[b] + need <= BINDING_VEC4S)
                .unwrap_or_else(|| {
                    panic!("the weights do not fit {WEIGHT_BINDINGS} uniform bindings ({name})")
                });
            for t in tensors {
                place.insert(t.name.clone(), (b, sizes[b]));
                sizes[b] += vec4s(t);
            }
        }
        WeightPacking { sizes, place }
    }

    /// Binding and `vec4` offset of tensor `name`.
    pub fn at(&self, name: &str) -> (usize, usize) {
        *self
            .place
            .get(name)
            .unwrap_or_else(|| panic!("tensor {name} is not in the layout"))
    }

    /// `(binding, base, stride)` with tensor `name(k)` at `base + stride * k`, k < count.
    fn affine(&self, count: usize, name: impl Fn(usize) -> String) -> (usize, usize, usize) {
        let (b, base) = self.at(&name(0));
        let stride = if count > 1 {
            self.at(&name(1)).1 - base
        } else {
            0
        };
        for k in 0..count {
            assert_eq!(
                self.at(&name(k)),
                (b, base + stride * k),
                "{} is not at a constant stride",
                name(k)
            );
        }
        (b, base, stride)
    }

    /// The buffers' contents for `weights`, each padded to at least one `vec4`.
    pub fn pack(&self, weights: &Weights) -> Vec<Vec<[f32; 4]>> {
        let mut out: Vec<Vec<[f32; 4]>> = self
            .sizes
            .iter()
            .map(|&n| vec![[0.0; 4]; n.max(1)])
            .collect();
        for t in packed_layout() {
            let (b, off) = self.at(&t.name);
            let residual: Vec<f32>;
            let v = match t.name.strip_suffix(".lo") {
                Some(base) => {
                    residual = weights
                        .get(base)
                        .iter()
                        .map(|&w| w - half::f16::from_f32(w).to_f32())
                        .collect();
                    &residual[..]
                }
                None => weights.get(&t.name),
            };
            let (rows, cols) = if t.bias {
                (1, t.rows)
            } else {
                (t.rows, t.cols)
            };
            let n4 = cols.div_ceil(4);
            for r in 0..rows {
                for c in 0..cols {
                    out[b][off + r * n4 + c / 4][c % 4] = v[r * cols + c];
                }
            }
        }
        out
    }
}

impl Default for WeightPacking {
    fn default() -> Self {
        Self::new()
    }
}

/// The activation after a dense layer.
#[derive(Clone, Copy, PartialEq)]
enum Act {
    Relu,
    Sigmoid,
}

/// A WGSL function body being written: lines and fresh names.
struct Code {
    text: String,
    next: usize,
}

impl Code {
    fn fresh(&mut self, prefix: &str) -> String {
        self.next += 1;
        format!("{prefix}{}", self.next)
    }

    fn line(&mut self, indent: usize, s: &str) {
        let _ = writeln!(self.text, "{}{s}", "    ".repeat(indent));
    }
}

/// A loop variable of the generated code, or its value where the loop is unrolled.
#[derive(Clone, Copy)]
enum Index<'a> {
    Const(usize),
    Var(&'a str),
}

/// A `vec4` offset into a weight binding: `base + stride * index`.
#[derive(Clone, Copy)]
struct Offset<'a> {
    base: usize,
    stride: usize,
    index: Index<'a>,
}

impl<'a> Offset<'a> {
    fn fixed(base: usize) -> Offset<'a> {
        Offset {
            base,
            stride: 0,
            index: Index::Const(0),
        }
    }

    /// The WGSL expression of this offset plus `k`.
    fn plus(&self, k: usize) -> String {
        match self.index {
            Index::Const(i) => format!("{}u", self.base + self.stride * i + k),
            Index::Var(v) => format!("({}u + {v} * {}u)", self.base + k, self.stride),
        }
    }
}

/// Where a dense layer's weights (or bias) are.
struct Tensor<'a> {
    binding: usize,
    offset: Offset<'a>,
    rows: usize,
    cols: usize,
}

/// How the generated code reads the weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Each of the 8 lanes of a subgroup reads a different weight `vec4`, and every lane takes
    /// each from its lane by `subgroupBroadcast`. For lavapipe: it reads a uniform at a constant
    /// offset once for all SIMD lanes but at any other offset (a loop's) once per lane, so a plain
    /// load in a loop fetches 8 copies of one weight; this way all 8 are useful. Needs subgroups
    /// of exactly 8 lanes in local-index order. Off, every lane reads every weight itself (a
    /// broadcast from the constant cache on GPUs).
    pub lanes: bool,
    /// The weights in 1D `rgba32f` textures instead of uniform buffers (lavapipe fetches a texel
    /// per lane with vector loads; a uniform at a varying offset, with a scalar load per lane and
    /// component).
    pub texture: bool,
    /// The three streams' code written out three times (every descriptor value read once, into
    /// a register, and every weight offset constant) instead of a loop over the streams.
    pub streams_unrolled: bool,
    /// Weights and activations in f16 (`enable f16;`, the adapter's `SHADER_F16`): each
    /// row's products accumulated in f16 `vec4`s, their sum, the bias and the activation
    /// function in f32, the descriptor's pooling in f32, and the output layer in f32 from
    /// hi + lo f16 pairs of its weights (see `SPLIT_IN_F16`). Uniform weights become
    /// a storage buffer of `vec4<f16>` (a uniform array's stride must be 16 bytes) or
    /// `rgba16float` textures.
    pub half: bool,
}

/// The shapes the renderer compiles, each a generated module (see [`crate::shader`]).
pub const SHAPES: [(&str, Shape); 5] = [
    (crate::shader::NETWORK, Shape::PLAIN),
    (
        crate::shader::NETWORK_LANES,
        Shape {
            lanes: true,
            ..Shape::PLAIN
        },
    ),
    (crate::shader::NETWORK_TEXTURES, Shape::TEXTURES),
    (
        crate::shader::NETWORK_HALF,
        Shape {
            half: true,
            ..Shape::PLAIN
        },
    ),
    (
        crate::shader::NETWORK_TEXTURES_HALF,
        Shape {
            half: true,
            ..Shape::TEXTURES
        },
    ),
];

/// Rows of a dense layer whose sums are accumulated together.
const ROWS_LIVE: usize = 1;

/// Lanes per subgroup the `lanes` shape is written for.
pub const LANES: u32 = 8;

impl Shape {
    /// Every lane reads every weight from uniform buffers, in f32 (GPUs).
    pub const PLAIN: Shape = Shape {
        lanes: false,
        texture: false,
        streams_unrolled: false,
        half: false,
    };

    /// Weights fetched from textures across the lanes of a subgroup, streams unrolled, f32
    /// (lavapipe).
    pub const TEXTURES: Shape = Shape {
        lanes: true,
        texture: true,
        streams_unrolled: true,
        half: false,
    };

    /// The f32 shape for a device: [`Shape::TEXTURES`] where it has subgroups of exactly
    /// [`LANES`] on a CPU (lavapipe), [`Shape::PLAIN`] on a GPU.
    pub fn for_device(info: &wgpu::AdapterInfo, features: wgpu::Features) -> Shape {
        let lanes = info.device_type == wgpu::DeviceType::Cpu
            && features.contains(wgpu::Features::SUBGROUP)
            && info.subgroup_min_size == LANES
            && info.subgroup_max_size == LANES;
        if lanes { Shape::TEXTURES } else { Shape::PLAIN }
    }

    /// This shape in f16 (`half`) or f32.
    pub fn with_half(self, half: bool) -> Shape {
        Shape { half, ..self }
    }

    /// The generated module of this shape.
    pub fn module(self) -> &'static str {
        SHAPES
            .iter()
            .find(|(_, s)| *s == self)
            .map(|(m, _)| *m)
            .unwrap_or_else(|| panic!("no module is generated for {self:?}"))
    }

    /// The shape of generated module `module`, if it is one.
    pub fn of_module(module: &str) -> Option<Shape> {
        SHAPES.iter().find(|(m, _)| *m == module).map(|(_, s)| *s)
    }

    /// The activations' WGSL type.
    fn vec4(self) -> &'static str {
        if self.half { "vec4<f16>" } else { "vec4<f32>" }
    }

    /// A WGSL literal of the activations' scalar type.
    fn literal(self, v: &str) -> String {
        format!("{v}{}", if self.half { "h" } else { "f" })
    }

    /// `e` (an f32 `vec4` expression) as an activation.
    fn to_act(self, e: &str) -> String {
        if self.half {
            format!("vec4<f16>({e})")
        } else {
            e.to_string()
        }
    }
}

/// `act(W x + b)` as `vec4` registers (rows padded with zeros to a whole `vec4`).
fn dense(
    c: &mut Code,
    ind: usize,
    x: &[String],
    w: &Tensor,
    bias: Option<&Tensor>,
    act: Act,
    shape: Shape,
) -> Vec<String> {
    let lanes = shape.lanes;
    // A weight vec4 as an activation-typed expression.
    let load = |b: usize, at: String| {
        if shape.texture {
            shape.to_act(&format!("textureLoad(w{b}, i32({at}), 0i)"))
        } else {
            format!("w{b}[{at}]")
        }
    };
    let n4 = w.cols.div_ceil(4);
    assert_eq!(x.len(), n4, "inputs of a {} x {} layer", w.rows, w.cols);
    let (full, tail) = (w.rows / 4, w.rows % 4);
    let blocks = full + (tail > 0) as usize;
    // The `rows` rows of a block whose weights start at `at(0)`: sum_k W[r][k] x[k], each kept
    // in the four components of a vec4 until the end.
    let block_rows = |c: &mut Code, ind: usize, at: &dyn Fn(usize) -> String, rows: usize| {
        let accs: Vec<String> = (0..rows).map(|_| c.fresh("acc")).collect();
        // Weight vec4 number v of the block (row v / n4, input v % n4), as an expression.
        let weights: Vec<String> = if lanes {
            let chunks: Vec<String> = (0..(rows * n4).div_ceil(LANES as usize))
                .map(|m| {
                    let ch = c.fresh("lanew");
                    let at = format!("{} + lane", at(m * LANES as usize));
                    c.line(ind, &format!("let {ch} = {};", load(w.binding, at)));
                    ch
                })
                .collect();
            (0..rows * n4)
                .map(|v| {
                    format!(
                        "subgroupBroadcast({}, {}u)",
                        chunks[v / LANES as usize],
                        v % LANES as usize
                    )
                })
                .collect()
        } else {
            (0..rows * n4).map(|v| load(w.binding, at(v))).collect()
        };
        // Rows in pairs: two rows' accumulators (8 SIMD registers on lavapipe) stay live, not
        // four (16: every AVX2 register, which made them spill).
        for pair in (0..rows).collect::<Vec<_>>().chunks(ROWS_LIVE) {
            for &r in pair {
                c.line(
                    ind,
                    &format!("var {} = {} * {};", accs[r], weights[r * n4], x[0]),
                );
            }
            for (k, xk) in x.iter().enumerate().skip(1) {
                for &r in pair {
                    let acc = &accs[r];
                    c.line(
                        ind,
                        &format!("{acc} = fma({}, {xk}, {acc});", weights[r * n4 + k]),
                    );
                }
            }
        }
        accs.iter()
            .map(|a| {
                let a = if shape.half {
                    let f = c.fresh("accf");
                    c.line(ind, &format!("let {f} = vec4<f32>({a});"));
                    f
                } else {
                    a.clone()
                };
                format!("(({a}.x + {a}.y) + ({a}.z + {a}.w))")
            })
            .collect::<Vec<String>>()
    };
    let finish = |c: &mut Code, ind: usize, sums: Vec<String>, block: Index| -> String {
        let v = c.fresh("blk");
        let mut e = format!("vec4<f32>({})", sums.join(", "));
        if let Some(b) = bias {
            let at = match block {
                Index::Const(j) => b.offset.plus(j),
                Index::Var(j) => format!("{} + {j}", b.offset.plus(0)),
            };
            let bias = load(b.binding, at);
            e = if shape.half {
                format!("{e} + vec4<f32>({bias})")
            } else {
                format!("{e} + {bias}")
            };
        }
        e = match act {
            Act::Relu => format!("max({e}, vec4<f32>(0.0f))"),
            Act::Sigmoid => format!("vec4<f32>(1.0f) / (vec4<f32>(1.0f) + exp(-({e})))"),
        };
        c.line(ind, &format!("let {v} = {};", shape.to_act(&e)));
        v
    };
    // Padding rows stay exactly 0 (the activation of 0 is not 0 for a sigmoid).
    let mask = |v: String, rows: usize| -> String {
        if rows == 4 {
            return v;
        }
        let m: Vec<String> = (0..4)
            .map(|i| shape.literal(if i < rows { "1.0" } else { "0.0" }))
            .collect();
        format!("{v} * {}({})", shape.vec4(), m.join(", "))
    };
    if full <= 1 {
        return (0..blocks)
            .map(|j| {
                let rows = if j < full { 4 } else { tail };
                let at = |k: usize| w.offset.plus(j * 4 * n4 + k);
                let mut sums = block_rows(c, ind, &at, rows);
                sums.resize(4, "0.0f".into());
                let v = finish(c, ind, sums, Index::Const(j));
                let y = c.fresh("act");
                c.line(ind, &format!("let {y} = {};", mask(v, rows)));
                y
            })
            .collect();
    }
    // Full blocks in a loop, their outputs rotated through registers; then the tail.
    let ys: Vec<String> = (0..blocks).map(|_| c.fresh("act")).collect();
    for y in &ys {
        c.line(
            ind,
            &format!("var {y} = {}({});", shape.vec4(), shape.literal("0.0")),
        );
    }
    let j = c.fresh("blkidx");
    c.line(
        ind,
        &format!("for (var {j} = 0u; {j} < {full}u; {j} = {j} + 1u) {{"),
    );
    let o = c.fresh("row");
    c.line(
        ind + 1,
        &format!("let {o} = {} + {j} * {}u;", w.offset.plus(0), 4 * n4),
    );
    let at = |k: usize| format!("{o} + {k}u");
    let sums = block_rows(c, ind + 1, &at, 4);
    let v = finish(c, ind + 1, sums, Index::Var(&j));
    for k in 0..full - 1 {
        c.line(ind + 1, &format!("{} = {};", ys[k], ys[k + 1]));
    }
    c.line(ind + 1, &format!("{} = {v};", ys[full - 1]));
    c.line(ind, "}");
    if tail > 0 {
        let at = |k: usize| w.offset.plus(full * 4 * n4 + k);
        let mut sums = block_rows(c, ind, &at, tail);
        sums.resize(4, "0.0f".into());
        let v = finish(c, ind, sums, Index::Const(full));
        c.line(ind, &format!("{} = {};", ys[full], mask(v, tail)));
    }
    ys
}

/// The WGSL module `network` (see the module docs): `fn network(q, g, gamma, albedo, lane)`
/// evaluates descriptor record q of `descriptors` (group 3, binding 0).
pub fn network_module(shape: Shape) -> String {
    let layout = mrpnn_nn::layout();
    let p = WeightPacking::new();
    let stencil = mrpnn_nn::Stencil::mrpnn();
    let starts = stencil.layer_starts();
    let dims = |name: &str| {
        let t = layout
            .iter()
            .find(|t| t.name == name)
            .unwrap_or_else(|| panic!("{name}"));
        (t.rows, t.cols)
    };
    let fixed = |name: &str| {
        let (binding, base) = p.at(name);
        let (rows, cols) = dims(name);
        Tensor {
            binding,
            offset: Offset::fixed(base),
            rows,
            cols,
        }
    };
    // Tensor `name(i)` of a group at a constant stride, for loop index `i`.
    let strided = |count: usize, i: Index<'static>, name: &dyn Fn(usize) -> String| {
        let (binding, base, stride) = p.affine(count, name);
        let (rows, cols) = dims(&name(0));
        Tensor {
            binding,
            offset: Offset {
                base,
                stride,
                index: i,
            },
            rows,
            cols,
        }
    };
    let mut m = String::new();
    if shape.half {
        m.push_str("enable f16;\n");
    }
    m.push_str("#import network_layout\n\n");
    let _ = writeln!(
        m,
        "// The network (algorithm.md section 5), generated by crates/render/src/network_code.rs from\n\
         // crates/nn ({}, {}): the activations in registers.\n",
        match (shape.lanes, shape.texture) {
            (true, true) => "weights fetched from textures across the lanes of a subgroup",
            (true, false) => "weights read across the lanes of a subgroup",
            _ => "weights read by every lane",
        },
        if shape.half { "f16" } else { "f32" }
    );
    for (b, n) in p.sizes.iter().enumerate() {
        if shape.texture {
            let _ = writeln!(m, "@group(2) @binding({b}) var w{b}: texture_1d<f32>;");
        } else if shape.half {
            let _ = writeln!(
                m,
                "@group(2) @binding({b}) var<storage, read> w{b}: array<vec4<f16>, {}u>;",
                n.max(&1)
            );
        } else {
            let _ = writeln!(
                m,
                "@group(2) @binding({b}) var<uniform> w{b}: array<vec4<f32>, {}u>;",
                n.max(&1)
            );
        }
    }
    let _ = writeln!(
        m,
        "// Descriptor records (RECORD_VEC4S texels each: the features, then g, gamma, albedo).\n\
         @group(3) @binding(0) var descriptors: texture_2d<f32>;\n"
    );
    let pool4 = (6 * LAYERS).div_ceil(4);
    let features4 = mrpnn_nn::FEATURE_WIDTH / 4;
    let _ = writeln!(
        m,
        "// The global pool (layer means, then maxes) and the albedo-independent features.\n\
         var<private> pool: array<vec4<f32>, {pool4}u>;\n\
         var<private> features: array<{}, {features4}u>;\n",
        shape.vec4()
    );

    // ---- Feature stage: per-layer SE, then the two branches per stream. ----
    let mut c = Code {
        text: String::new(),
        next: 0,
    };
    let stream4 = POINTS / 4;
    // With the streams unrolled, every descriptor vec4 is read once, into a register.
    let desc = |i: usize| {
        if shape.streams_unrolled {
            format!("dsc{i}")
        } else {
            format!("textureLoad(descriptors, record_texel(q, {i}u), 0i)")
        }
    };
    if shape.streams_unrolled {
        for i in 0..STREAMS.len() * stream4 {
            c.line(
                1,
                &format!("let dsc{i} = textureLoad(descriptors, record_texel(q, {i}u), 0i);"),
            );
        }
    }
    let mut pool_slots: Vec<String> = vec![String::new(); 6 * LAYERS];
    let mut se = Vec::new();
    for k in 0..LAYERS {
        let (n, start4) = (starts[k + 1] - starts[k], starts[k] / 4);
        let (mut means, mut maxes) = (Vec::new(), Vec::new());
        for s in 0..STREAMS.len() {
            let (sum, mx) = (c.fresh("sum"), c.fresh("mx"));
            let d = |i: usize| desc(s * stream4 + start4 + i);
            c.line(1, &format!("var {sum} = {};", d(0)));
            c.line(1, &format!("var {mx} = {sum};"));
            for i in 1..n / 4 {
                let v = c.fresh("dv");
                c.line(1, &format!("let {v} = {};", d(i)));
                c.line(1, &format!("{sum} = {sum} + {v};"));
                c.line(1, &format!("{mx} = max({mx}, {v});"));
            }
            let (mean, max) = (c.fresh("mean"), c.fresh("mxv"));
            c.line(
                1,
                &format!("let {mean} = (({sum}.x + {sum}.y) + ({sum}.z + {sum}.w)) / {n}.0f;"),
            );
            c.line(
                1,
                &format!("let {max} = max(max({mx}.x, {mx}.y), max({mx}.z, {mx}.w));"),
            );
            pool_slots[3 * k + s] = mean.clone();
            pool_slots[3 * LAYERS + 3 * k + s] = max.clone();
            means.push(mean);
            maxes.push(max);
        }
        let x: Vec<String> = [
            format!(
                "vec4<f32>({}, {}, {}, {})",
                means[0], means[1], means[2], maxes[0]
            ),
            format!("vec4<f32>({}, {}, g, gamma)", maxes[1], maxes[2]),
        ]
        .iter()
        .map(|e| {
            let v = c.fresh("sein");
            c.line(1, &format!("let {v} = {};", shape.to_act(e)));
            v
        })
        .collect();
        let name = if k < LOW_LAYERS {
            format!("low.se{k}")
        } else {
            format!("high.se{}", k - LOW_LAYERS)
        };
        let fc1 = fixed(&format!("{name}.fc1.weight"));
        let h = dense(&mut c, 1, &x, &fc1, None, Act::Relu, shape);
        let fc2 = fixed(&format!("{name}.fc2.weight"));
        let sc = dense(&mut c, 1, &h, &fc2, None, Act::Sigmoid, shape);
        se.push(sc[0].clone());
    }
    for (j, slots) in pool_slots.chunks(4).enumerate() {
        c.line(1, &format!("pool[{j}u] = vec4<f32>({});", slots.join(", ")));
    }
    // The two branches of one stream (`s`: its index, or a loop variable).
    let stream = |c: &mut Code, s: Index<'static>, ind: usize| {
        let read = |i: usize| match s {
            Index::Const(s) => desc(s * stream4 + i),
            Index::Var(v) => {
                format!("textureLoad(descriptors, record_texel(q, {v} * {stream4}u + {i}u), 0i)")
            }
        };
        let lane = match s {
            Index::Const(s) => format!(".{}", ["x", "y", "z"][s]),
            Index::Var(v) => format!("[{v}]"),
        };
        let raw = |c: &mut Code, k: usize| -> Vec<String> {
            (0..(starts[k + 1] - starts[k]) / 4)
                .map(|i| {
                    let r = c.fresh("raw");
                    let e = shape.to_act(&read(starts[k] / 4 + i));
                    c.line(ind, &format!("let {r} = {e};"));
                    r
                })
                .collect()
        };
        let scaled = |c: &mut Code, k: usize, raw: &[String]| -> Vec<String> {
            raw.iter()
                .map(|r| {
                    let v = c.fresh("xin");
                    c.line(ind, &format!("let {v} = {r} * {}{lane};", se[k]));
                    v
                })
                .collect()
        };
        let add = |c: &mut Code, a: &[String], b: &[String]| -> Vec<String> {
            a.iter()
                .zip(b)
                .map(|(a, b)| {
                    let v = c.fresh("hid");
                    c.line(ind, &format!("let {v} = {a} + {b};"));
                    v
                })
                .collect()
        };
        let block = |c: &mut Code, branch: &str, k: usize, x: &[String]| {
            let w = strided(STREAMS.len(), s, &|s| {
                format!("{branch}.{}.block{k}.weight", STREAMS[s])
            });
            let b = strided(STREAMS.len(), s, &|s| {
                format!("{branch}.{}.block{k}.bias", STREAMS[s])
            });
            dense(c, ind, x, &w, Some(&b), Act::Relu, shape)
        };
        // Low-frequency branch: h0 = f0(x0) + raw0; then per layer either h = f(x + h) + raw or
        // h = concat(f(x + h), raw), whichever keeps h as wide as the next layer; out = f8(h).
        let mut h: Vec<String> = Vec::new();
        for k in 0..LOW_LAYERS {
            let r = raw(c, k);
            let x = scaled(c, k, &r);
            let input = if k == 0 { x } else { add(c, &x, &h) };
            let out = block(c, "low", k, &input);
            let concat =
                k + 1 < LOW_LAYERS && (out.len() + r.len()) * 4 == starts[k + 2] - starts[k + 1];
            h = if concat {
                [out, r].concat()
            } else {
                add(c, &out, &r)
            };
        }
        let low_out = block(c, "low", LOW_LAYERS, &h);
        let slot = |j: usize, per: usize, first: usize| match s {
            Index::Const(s) => format!("{}u", first + s * per + j),
            Index::Var(v) => format!("{first}u + {v} * {per}u + {j}u"),
        };
        for (j, v) in low_out.iter().enumerate() {
            c.line(
                ind,
                &format!("features[{}] = {v};", slot(j, low_out.len(), 0)),
            );
        }
        let mut g_h: Vec<String> = Vec::new();
        for k in 0..HIGH_LAYERS {
            let r = raw(c, LOW_LAYERS + k);
            let x = scaled(c, LOW_LAYERS + k, &r);
            let input = if k == 0 { x } else { add(c, &x, &g_h) };
            let out = block(c, "high", k, &input);
            g_h = add(c, &out, &r);
        }
        let high_out = block(c, "high", HIGH_LAYERS, &g_h);
        let low_total = STREAMS.len() * low_out.len();
        for (j, v) in high_out.iter().enumerate() {
            c.line(
                ind,
                &format!("features[{}] = {v};", slot(j, high_out.len(), low_total)),
            );
        }
        (low_out.len(), high_out.len())
    };
    let (low_out, high_out) = if shape.streams_unrolled {
        let widths: Vec<(usize, usize)> = (0..STREAMS.len())
            .map(|s| stream(&mut c, Index::Const(s), 1))
            .collect();
        widths[0]
    } else {
        c.line(
            1,
            &format!("for (var s = 0u; s < {}u; s = s + 1u) {{", STREAMS.len()),
        );
        let widths = stream(&mut c, Index::Var("s"), 2);
        c.line(1, "}");
        widths
    };
    let _ = writeln!(
        m,
        "// Fills `pool` and `features` from descriptor record q.\n\
         fn feature_stage(q: u32, g: f32, gamma: f32, lane: u32) {{\n{}}}\n",
        c.text
    );

    // ---- Albedo stage ----
    let mut c = Code {
        text: String::new(),
        next: 0,
    };
    c.line(1, "let a2 = albedo * albedo;");
    c.line(1, "let scalars_f32 = vec4<f32>(g, gamma, a2 * a2, 0.0f);");
    c.line(
        1,
        &format!("let scalars = {};", shape.to_act("scalars_f32")),
    );
    let embed = fixed("albedo.embed.weight");
    let embed_b = fixed("albedo.embed.bias");
    let e = dense(
        &mut c,
        1,
        &["scalars".to_string()],
        &embed,
        Some(&embed_b),
        Act::Relu,
        shape,
    );
    let mut pool_in: Vec<String> = (0..pool4)
        .map(|j| {
            let v = c.fresh("poolin");
            c.line(
                1,
                &format!("let {v} = {};", shape.to_act(&format!("pool[{j}u]"))),
            );
            v
        })
        .collect();
    pool_in.push("scalars".into());
    let fc1 = fixed("albedo.se.fc1.weight");
    let h = dense(&mut c, 1, &pool_in, &fc1, None, Act::Relu, shape);
    let fc2 = fixed("albedo.se.fc2.weight");
    let sc = dense(&mut c, 1, &h, &fc2, None, Act::Sigmoid, shape);
    // The six segments: low A, B, C, then high A, B, C.
    let low_total = STREAMS.len() * low_out;
    let mut z: Vec<String> = Vec::new();
    for j in 0..features4 {
        let seg = if j < low_total {
            j / low_out
        } else {
            STREAMS.len() + (j - low_total) / high_out
        };
        let v = c.fresh("zin");
        c.line(
            1,
            &format!("let {v} = features[{j}u] * {}[{}u];", sc[seg / 4], seg % 4),
        );
        z.push(v);
    }
    z.extend(e);
    let mut y = z;
    let reduce_layers = layout
        .iter()
        .filter(|t| t.name.starts_with("albedo.reduce") && !t.bias)
        .count();
    for k in 0..reduce_layers {
        let w = fixed(&format!("albedo.reduce{k}.weight"));
        let b = fixed(&format!("albedo.reduce{k}.bias"));
        y = dense(&mut c, 1, &y, &w, Some(&b), Act::Relu, shape);
    }
    let res_blocks = layout
        .iter()
        .filter(|t| t.name.ends_with(".fca.weight"))
        .count();
    // y = y + ReLU(fcb ReLU(fca y)) per residual block.
    let res = |c: &mut Code, b: Index<'static>, ind: usize, x: &[String]| -> Vec<String> {
        let half = |c: &mut Code, name: &str, x: &[String]| {
            let w = strided(res_blocks, b, &|b| format!("albedo.res{b}.{name}.weight"));
            let bias = strided(res_blocks, b, &|b| format!("albedo.res{b}.{name}.bias"));
            dense(c, ind, x, &w, Some(&bias), Act::Relu, shape)
        };
        let t = half(c, "fca", x);
        let u = half(c, "fcb", &t);
        x.iter()
            .zip(&u)
            .map(|(a, b)| {
                let v = c.fresh("res");
                c.line(ind, &format!("let {v} = {a} + {b};"));
                v
            })
            .collect()
    };
    let carried: Vec<String> = y.iter().map(|_| c.fresh("carry")).collect();
    for (cv, yv) in carried.iter().zip(&y) {
        c.line(1, &format!("var {cv} = {yv};"));
    }
    c.line(
        1,
        &format!("for (var b = 0u; b < {res_blocks}u; b = b + 1u) {{"),
    );
    let next = res(&mut c, Index::Var("b"), 2, &carried);
    for (cv, nv) in carried.iter().zip(&next) {
        c.line(2, &format!("{cv} = {nv};"));
    }
    c.line(1, "}");
    y = carried;
    let out_w = fixed("albedo.output.weight");
    let out_b = fixed("albedo.output.bias");
    if shape.half {
        // In f32, from the hi + lo f16 pairs of SPLIT_IN_F16 (constant offsets: one load for
        // all lanes, no broadcast needed).
        let load = |name: &str, k: usize| {
            let (b, off) = p.at(name);
            if shape.texture {
                format!("textureLoad(w{b}, i32({}u), 0i)", off + k)
            } else {
                format!("vec4<f32>(w{b}[{}u])", off + k)
            }
        };
        assert_eq!(
            y.len(),
            out_w.cols.div_ceil(4),
            "inputs of the output layer"
        );
        c.line(1, "var out_acc = vec4<f32>(0.0f);");
        for (k, yk) in y.iter().enumerate() {
            let w = format!(
                "{} + {}",
                load("albedo.output.weight", k),
                load("albedo.output.weight.lo", k)
            );
            c.line(1, &format!("out_acc = fma({w}, vec4<f32>({yk}), out_acc);"));
        }
        c.line(
            1,
            &format!(
                "let out_bias = {} + {};",
                load("albedo.output.bias", 0),
                load("albedo.output.bias.lo", 0)
            ),
        );
        c.line(
            1,
            "return max(((out_acc.x + out_acc.y) + (out_acc.z + out_acc.w)) + out_bias.x, 0.0f);",
        );
    } else {
        let out = dense(&mut c, 1, &y, &out_w, Some(&out_b), Act::Relu, shape);
        c.line(1, &format!("return f32({}.x);", out[0]));
    }
    let _ = writeln!(
        m,
        "// yhat for one albedo channel value (after feature_stage).\n\
         fn albedo_stage(g: f32, gamma: f32, albedo: f32, lane: u32) -> f32 {{\n{}}}\n",
        c.text
    );
    m.push_str(
        "fn decode(yhat: f32, albedo: f32) -> f32 {
    let a2 = albedo * albedo;
    return max(exp(yhat) - 1.0f, 0.0f) * a2 * a2;
}

// Decoded S_ms per channel for descriptor record q; the albedo stage runs once per
// distinct channel value. `lane`: the invocation's lane in its subgroup (local index % 8; read
// only by the `lanes` shape, which needs every lane of the subgroup here).
fn network(q: u32, g: f32, gamma: f32, albedo: vec3<f32>, lane: u32) -> vec3<f32> {
    feature_stage(q, g, gamma, lane);
    var out = vec3<f32>(0.0f);
    for (var c = 0u; c < 3u; c = c + 1u) {
        var same = 3u;
        for (var p = 0u; p < c; p = p + 1u) {
            if (albedo[p] == albedo[c] && same == 3u) {
                same = p;
            }
        }
        if (same < 3u) {
            out[c] = out[same];
        } else {
            out[c] = decode(albedo_stage(g, gamma, albedo[c], lane), albedo[c]);
        }
    }
    return out;
}
",
    );
    m
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_weights_fit_and_every_tensor_is_placed_once() {
        let p = super::WeightPacking::new();
        assert!(p.sizes.iter().all(|&n| n <= super::BINDING_VEC4S));
        let layout = mrpnn_nn::layout();
        let mut spans: Vec<(usize, usize, usize)> = layout
            .iter()
            .map(|t| {
                let (b, o) = p.at(&t.name);
                (b, o, o + super::vec4s(t))
            })
            .collect();
        spans.sort();
        for w in spans.windows(2) {
            assert!(w[0].0 != w[1].0 || w[0].2 <= w[1].1, "overlap: {w:?}");
        }
    }
}
