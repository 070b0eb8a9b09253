//! The authors' published network as their release carries it: `core/NNWeight.cuh`, a CUDA
//! header of 146 float arrays (130 `__constant__`, 16 `const`), each a tensor of [`layout`]
//! under the release's own name, in the same `[out, in]` row-major order. [`parse_cuda_header`]
//! reads one into [`Weights`]. The header and the weights are the authors', under GPL-3.0
//! ([`AUTHORS_LICENCE`]): this crate holds none of their numbers, only the names.

use crate::layout::{STREAMS, TensorSpec, layout};
use crate::{Weights, WeightsError};
use std::collections::BTreeMap;
use std::path::Path;

/// What a user of imported weights must know, printed wherever they are imported.
pub const AUTHORS_LICENCE: &str = "The MRPNN authors' weights are licensed under GPL-3.0 (their \
    release, core/NNWeight.cuh). Using them is your choice and your licence to keep: this \
    project neither ships nor redistributes them.";

/// The header's name for tensor `t` of [`layout`]: `L` the low-frequency branch and `LD` the
/// high one, then the stream (`""` density, `_Tr` transmittance, `_Hg` phase), the block and
/// `1`; `[LD]SE{k}1` / `2` the layers' SE; `LSEFin` the albedo stage's SE, `LGGS` its
/// embedding, `LC0`-`LC2` and `LX` the reductions, `LX0`-`LX11` the residual halves in order,
/// `LX12` the output; `W` a weight, `B` a bias.
pub fn header_name(t: &TensorSpec) -> String {
    let kind = if t.bias { "B" } else { "W" };
    let parts: Vec<&str> = t.name.split('.').collect();
    let stream = |s: &str| match STREAMS.iter().position(|x| *x == s) {
        Some(0) => "",
        Some(1) => "_Tr",
        Some(2) => "_Hg",
        _ => panic!("unknown stream {s} in {}", t.name),
    };
    let number = |s: &str, prefix: &str| -> usize {
        s.strip_prefix(prefix)
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{} is not {prefix}N", t.name))
    };
    let branch = |b: &str| if b == "low" { "L" } else { "LD" };
    match parts.as_slice() {
        [b @ ("low" | "high"), se, fc, _] if se.starts_with("se") => {
            format!(
                "{}SE{}{}{kind}",
                branch(b),
                number(se, "se"),
                number(fc, "fc")
            )
        }
        [b @ ("low" | "high"), s, block, _] => {
            format!(
                "{}{}{}1{kind}",
                branch(b),
                stream(s),
                number(block, "block")
            )
        }
        ["albedo", "se", fc, _] => format!("LSEFin{}{kind}", number(fc, "fc")),
        ["albedo", "embed", _] => format!("LGGS{kind}"),
        ["albedo", "reduce3", _] => format!("LX{kind}"),
        ["albedo", r, _] if r.starts_with("reduce") => format!("LC{}{kind}", number(r, "reduce")),
        ["albedo", r, half, _] if r.starts_with("res") => {
            let k = 2 * number(r, "res") + usize::from(*half == "fcb");
            format!("LX{k}{kind}")
        }
        ["albedo", "output", _] => format!("LX12{kind}"),
        _ => panic!("no header name for {}", t.name),
    }
}

/// One array of the header: its declared length and its values' text.
struct Array<'a> {
    declared: usize,
    values: &'a str,
    line: usize,
}

/// The `float NAME[N] = { ... };` arrays of `text`, by name.
fn arrays(text: &str) -> Result<BTreeMap<&str, Array<'_>>, String> {
    let mut out = BTreeMap::new();
    let mut rest = text;
    while let Some(i) = rest.find("float ") {
        let at = text.len() - rest.len() + i;
        let line = text[..at].lines().count().max(1);
        let decl = &rest[i + "float ".len()..];
        let open = decl
            .find('[')
            .ok_or_else(|| format!("line {line}: a float declaration without [N]"))?;
        let name = decl[..open].trim();
        let close = decl[open..]
            .find(']')
            .ok_or_else(|| format!("line {line}: {name}: no closing ]"))?
            + open;
        let declared: usize = decl[open + 1..close].trim().parse().map_err(|_| {
            format!(
                "line {line}: {name}: the length {:?} is not a number",
                &decl[open + 1..close]
            )
        })?;
        let body_start = decl[close..]
            .find('{')
            .ok_or_else(|| format!("line {line}: {name}: no {{ values }}"))?
            + close;
        let body_end = decl[body_start..].find('}').ok_or_else(|| {
            format!("line {line}: {name}: its values end without }} (a truncated header?)")
        })? + body_start;
        let array = Array {
            declared,
            values: &decl[body_start + 1..body_end],
            line,
        };
        if out.insert(name, array).is_some() {
            return Err(format!("line {line}: {name} is declared twice"));
        }
        rest = &decl[body_end..];
    }
    Ok(out)
}

/// The network in the authors' header `text`, checked against [`layout`]: every tensor
/// present under its header name ([`header_name`]), with as many values as its shape and as the
/// array declares, each a finite number, and no array the network does not have. The error
/// names the array (and its line) that is wrong.
pub fn parse_cuda_header(text: &str) -> Result<Weights, String> {
    let found = arrays(text)?;
    if found.is_empty() {
        return Err("no float arrays: not the authors' NNWeight.cuh".into());
    }
    let specs = layout();
    let mut tensors = BTreeMap::new();
    for t in &specs {
        let name = header_name(t);
        let a = found.get(name.as_str()).ok_or_else(|| {
            format!(
                "no array {name} (the network's {}, {:?})",
                t.name,
                t.shape()
            )
        })?;
        let values = a
            .values
            .split(',')
            .map(str::trim)
            .filter(|v| !v.is_empty())
            .enumerate()
            .map(|(i, v)| {
                v.trim_end_matches(['f', 'F'])
                    .parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "line {}: {name} value {i}: {v:?} is not a finite number",
                            a.line
                        )
                    })
            })
            .collect::<Result<Vec<f32>, String>>()?;
        if a.declared != t.len() || values.len() != t.len() {
            return Err(format!(
                "line {}: {name} declares {} values and holds {}; the network's {} {:?} needs {}",
                a.line,
                a.declared,
                values.len(),
                t.name,
                t.shape(),
                t.len()
            ));
        }
        tensors.insert(t.name.clone(), values);
    }
    let known: Vec<String> = specs.iter().map(header_name).collect();
    if let Some(extra) = found.keys().find(|n| !known.iter().any(|k| k == *n)) {
        return Err(format!("array {extra} is not part of the network"));
    }
    Weights::from_tensors(tensors)
}

/// Reads and parses the header at `path` ([`parse_cuda_header`]).
pub fn load_cuda_header(path: &Path) -> Result<Weights, WeightsError> {
    let text = std::fs::read_to_string(path).map_err(|e| WeightsError::Io {
        path: path.into(),
        source: e,
    })?;
    parse_cuda_header(&text).map_err(|problem| WeightsError::Invalid {
        path: path.into(),
        problem,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every tensor has a header name of its own, in the release's naming.
    #[test]
    fn header_names_are_unique_and_follow_the_release() {
        let names: Vec<String> = layout().iter().map(header_name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
        for (ours, theirs) in [
            ("high.density.block0.weight", "LD01W"),
            ("low.transmittance.block8.bias", "L_Tr81B"),
            ("low.phase.block5.weight", "L_Hg51W"),
            ("high.se3.fc2.weight", "LDSE32W"),
            ("low.se7.fc1.weight", "LSE71W"),
            ("albedo.se.fc1.weight", "LSEFin1W"),
            ("albedo.embed.bias", "LGGSB"),
            ("albedo.reduce2.weight", "LC2W"),
            ("albedo.reduce3.bias", "LXB"),
            ("albedo.res5.fcb.weight", "LX11W"),
            ("albedo.output.bias", "LX12B"),
        ] {
            let t = layout().into_iter().find(|t| t.name == ours).unwrap();
            assert_eq!(header_name(&t), theirs);
        }
    }

    /// A header of this crate's own random weights round-trips, and broken ones are refused
    /// with the array named.
    #[test]
    fn a_written_header_round_trips_and_broken_ones_are_refused() {
        let w = Weights::random(3, 0.5);
        let mut text = String::from("#pragma once\n");
        for t in layout() {
            let values: Vec<String> = w.get(&t.name).iter().map(|v| format!("{v:?}")).collect();
            text.push_str(&format!(
                "__device__ __constant__ float {}[{}] = {{\n{}\n}};\n",
                header_name(&t),
                t.len(),
                values.join(",")
            ));
        }
        let back = parse_cuda_header(&text).unwrap();
        for t in layout() {
            assert_eq!(back.get(&t.name), w.get(&t.name), "{}", t.name);
        }
        let missing = text.replace("float LX12B[1]", "float LX99B[1]");
        let e = parse_cuda_header(&missing).unwrap_err();
        assert!(e.contains("no array LX12B") || e.contains("LX99B"), "{e}");
        let truncated = &text[..text.len() / 2];
        assert!(parse_cuda_header(truncated).is_err());
        let count = text.replacen("float LD01W[64]", "float LD01W[65]", 1);
        let e = parse_cuda_header(&count).unwrap_err();
        assert!(e.contains("LD01W declares 65 values and holds 64"), "{e}");
        let at = text.find("float LGGSW[24] = {\n").unwrap() + "float LGGSW[24] = {\n".len();
        let mut nan = text.clone();
        nan.insert_str(at, "x1,");
        let e = parse_cuda_header(&nan).unwrap_err();
        assert!(
            e.contains("LGGSW value 0: \"x1\" is not a finite number"),
            "{e}"
        );
    }
}
