//! Dense layers as generated WGSL: [`dense`] writes `act(W x + b)` into `vec4` registers,
//! reading the weights where [`super::packing::WeightPacking`] put them, as the [`Shape`] says.

use super::shape::{LANES, Shape};
use std::fmt::Write as _;

/// The activation after a dense layer.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Act {
    Relu,
    Sigmoid,
}

/// A WGSL function body being written: lines and fresh names.
pub(super) struct Code {
    pub(super) text: String,
    pub(super) next: usize,
}

impl Code {
    pub(super) fn fresh(&mut self, prefix: &str) -> String {
        self.next += 1;
        format!("{prefix}{}", self.next)
    }

    pub(super) fn line(&mut self, indent: usize, s: &str) {
        let _ = writeln!(self.text, "{}{s}", "    ".repeat(indent));
    }
}

/// A loop variable of the generated code, or its value where the loop is unrolled.
#[derive(Clone, Copy)]
pub(super) enum Index<'a> {
    Const(usize),
    Var(&'a str),
}

/// A `vec4` offset into a weight binding: `base + stride * index`.
#[derive(Clone, Copy)]
pub(super) struct Offset<'a> {
    pub(super) base: usize,
    pub(super) stride: usize,
    pub(super) index: Index<'a>,
}

impl<'a> Offset<'a> {
    pub(super) fn fixed(base: usize) -> Offset<'a> {
        Offset {
            base,
            stride: 0,
            index: Index::Const(0),
        }
    }

    /// The WGSL expression of this offset plus `k`.
    pub(super) fn plus(&self, k: usize) -> String {
        match self.index {
            Index::Const(i) => format!("{}u", self.base + self.stride * i + k),
            Index::Var(v) => format!("({}u + {v} * {}u)", self.base + k, self.stride),
        }
    }
}

/// Where a dense layer's weights (or bias) are.
pub(super) struct Tensor<'a> {
    pub(super) binding: usize,
    pub(super) offset: Offset<'a>,
    pub(super) rows: usize,
    pub(super) cols: usize,
}

/// Rows of a dense layer whose sums are accumulated together.
pub(super) const ROWS_LIVE: usize = 1;

/// `act(W x + b)` as `vec4` registers (rows padded with zeros to a whole `vec4`).
pub(super) fn dense(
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
