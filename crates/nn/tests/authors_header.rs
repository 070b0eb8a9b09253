//! The authors' CUDA header (`../shared/reference/NNWeight.cuh`, GPL-3.0, read only here)
//! imports to exactly their converted safetensors (`mrpnn-official.safetensors`), tensor for
//! tensor and bit for bit, and altered copies of it are refused with the array named.

use mrpnn_nn::{Weights, layout, parse_cuda_header};

fn header() -> Option<String> {
    let test = "the_authors_header_imports_bit_for_bit";
    let path = mrpnn_testkit::reference_or_skip(test, "NNWeight.cuh")?;
    Some(std::fs::read_to_string(path).unwrap())
}

#[test]
fn the_authors_header_imports_bit_for_bit() {
    let Some(text) = header() else { return };
    let Some(reference) = mrpnn_testkit::reference_or_skip(
        "the_authors_header_imports_bit_for_bit",
        "mrpnn-official.safetensors",
    ) else {
        return;
    };
    let imported = parse_cuda_header(&text).unwrap();
    let want = Weights::load(&reference).unwrap();
    for t in layout() {
        let (a, b) = (imported.get(&t.name), want.get(&t.name));
        assert_eq!(a.len(), b.len(), "{}", t.name);
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(x.to_bits(), y.to_bits(), "{} [{i}]: {x} vs {y}", t.name);
        }
    }
    // Written and read back as safetensors, the file is the same network.
    let back = Weights::from_bytes(&imported.to_bytes()).unwrap();
    assert_eq!(
        back.get("albedo.output.bias"),
        want.get("albedo.output.bias")
    );
}

#[test]
fn an_altered_header_is_refused_with_the_array_named() {
    let Some(text) = header() else { return };
    // A missing array.
    let start = text.find("__device__ __constant__ float LGGSW[").unwrap();
    let end = start + text[start..].find("};").unwrap() + 2;
    let missing = format!("{}{}", &text[..start], &text[end..]);
    let e = parse_cuda_header(&missing).unwrap_err();
    assert!(e.contains("no array LGGSW"), "{e}");
    // A wrong count: one value fewer than declared.
    let at = text.find("float LX12W[16] = {").unwrap();
    let first_comma = at + text[at..].find(',').unwrap();
    let body_start = at + text[at..].find('{').unwrap() + 1;
    let short = format!("{}{}", &text[..body_start], &text[first_comma + 1..]);
    let e = parse_cuda_header(&short).unwrap_err();
    assert!(e.contains("LX12W declares 16 values and holds 15"), "{e}");
    // A value that is not a number.
    let nan = format!("{}nan,{}", &text[..body_start], &text[first_comma + 1..]);
    let e = parse_cuda_header(&nan).unwrap_err();
    assert!(
        e.contains("LX12W value 0: \"nan\" is not a finite number"),
        "{e}"
    );
    let word = format!("{}0.5q,{}", &text[..body_start], &text[first_comma + 1..]);
    assert!(
        parse_cuda_header(&word)
            .unwrap_err()
            .contains("LX12W value 0")
    );
    // A truncated file (cut inside an array).
    let e = parse_cuda_header(&text[..text.len() * 2 / 3]).unwrap_err();
    assert!(e.contains("truncated") || e.contains("no array"), "{e}");
    // Not the header at all.
    assert!(parse_cuda_header("#pragma once\n").is_err());
}
