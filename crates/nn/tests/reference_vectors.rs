//! The CPU network against `shared/reference/network-vectors.json`: the authors' weights on
//! real descriptors, decoded S_ms computed independently in float64.

use mrpnn_nn::{Network, Weights, reference_vectors};
use mrpnn_testkit::reference_or_skip;

#[test]
fn cpu_network_reproduces_the_reference_vectors() {
    let test = "cpu_network_reproduces_the_reference_vectors";
    let (Some(wp), Some(vp)) = (
        reference_or_skip(test, "mrpnn-official.safetensors"),
        reference_or_skip(test, "network-vectors.json"),
    ) else {
        return;
    };
    let net = Network::new(Weights::load(&wp).unwrap());
    let vectors = reference_vectors(&std::fs::read_to_string(vp).unwrap()).unwrap();
    assert_eq!(vectors.len(), 48);
    let mut worst = 0f64;
    for v in vectors {
        let (d, a, want) = (v.descriptor, v.albedo, v.s_ms);
        let got = net.s_ms(&d, [a; 3])[0] as f64;
        let err = (got - want).abs() / want.abs().max(1e-2);
        worst = worst.max(err);
        assert!(
            (got - want).abs() <= 1e-5 * want.abs() + 1e-7,
            "albedo {a}: {got} vs {want}"
        );
    }
    eprintln!("CPU network vs reference vectors: max relative difference {worst:e}");
}

#[test]
fn weights_files_are_checked_tensor_by_tensor() {
    let w = Weights::random(1, 0.1);
    let bytes = w.to_bytes();
    assert_eq!(Weights::from_bytes(&bytes).unwrap(), w);
    // Wrong shape, missing tensor, extra tensor, NaN, garbage.
    type Tensors = Vec<(String, Vec<f32>, Vec<usize>)>;
    let edit = |f: &dyn Fn(&mut Tensors)| -> String {
        let mut t: Tensors = mrpnn_nn::layout()
            .iter()
            .map(|s| (s.name.clone(), w.get(&s.name).to_vec(), s.shape()))
            .collect();
        f(&mut t);
        let bytes: Vec<(String, Vec<u8>, Vec<usize>)> = t
            .into_iter()
            .map(|(n, v, s)| (n, v.iter().flat_map(|x| x.to_le_bytes()).collect(), s))
            .collect();
        let views: Vec<(String, safetensors::tensor::TensorView)> = bytes
            .iter()
            .map(|(n, b, s)| {
                (
                    n.clone(),
                    safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                        .unwrap(),
                )
            })
            .collect();
        Weights::from_bytes(&safetensors::serialize(views, None).unwrap()).unwrap_err()
    };
    let e = edit(&|t| {
        t[0].2 = vec![8, 4];
        t[0].1.truncate(32);
    });
    assert!(
        e.contains("low.se0.fc1.weight") && e.contains("shape"),
        "{e}"
    );
    let e = edit(&|t| {
        t.retain(|x| x.0 != "albedo.output.bias");
    });
    assert!(e.contains("missing tensor \"albedo.output.bias\""), "{e}");
    let e = edit(&|t| t.push(("extra.weight".into(), vec![1.0], vec![1])));
    assert!(e.contains("extra.weight"), "{e}");
    let e = edit(&|t| t[5].1[3] = f32::NAN);
    assert!(e.contains("non-finite"), "{e}");
    assert!(
        Weights::from_bytes(b"not a safetensors file")
            .unwrap_err()
            .contains("safetensors")
    );
}

#[test]
fn truncated_and_bit_flipped_weights_never_panic() {
    let bytes = Weights::random(3, 0.1).to_bytes();
    let mut rng = mrpnn_testkit::Lcg(7);
    let mut next = || rng.bits() as usize;
    let mut accepted = 0;
    for cut in (0..bytes.len()).step_by(bytes.len() / 500) {
        accepted += Weights::from_bytes(&bytes[..cut]).is_ok() as u32;
    }
    assert_eq!(accepted, 0, "a truncated file must be refused");
    for k in 0..2000 {
        let mut b = bytes.clone();
        // Half of the flips land in the JSON header, where they change names, shapes, offsets.
        let range = if k % 2 == 0 {
            4096.min(b.len())
        } else {
            b.len()
        };
        let i = next() % range;
        b[i] ^= 1 << (next() % 8);
        let _ = Weights::from_bytes(&b);
    }
}
