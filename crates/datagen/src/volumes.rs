//! The volumes of the data set, by name: the training family (procedural clouds of four kinds,
//! augmented clouds and analytic shapes), the validation volumes the trainer holds out, and the
//! test volumes, which gen-data never samples (the quality table uses them).

use mrpnn_volume::DenseGrid;
use mrpnn_volume::procedural::{self, Shape};

/// Which part of the data a volume belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Trained on.
    Train,
    /// Sampled by gen-data, held out by the trainer to choose the checkpoint.
    Validation,
    /// Never sampled for training: the held-out quality table.
    Test,
}

/// A volume of the data set: a name, its split, and how to make it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeSpec {
    /// Stable name (`kind-seed`).
    pub name: &'static str,
    /// Its split.
    pub split: Split,
    kind: Kind,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Cumulus(u64),
    Stratus(u64),
    Wispy(u64),
    DenseCore(u64),
    /// Cumulus with blur passes and noise mixing (the paper's augmentation).
    Augmented(u64, u32, f32),
    Shape(Shape),
}

const fn spec(name: &'static str, split: Split, kind: Kind) -> VolumeSpec {
    VolumeSpec { name, split, kind }
}

/// Every named volume. Seeds 1 and 2 (the default cloud, the oracle test's cloud) are test
/// volumes, so no training volume shares a generator seed with them.
pub const ALL: &[VolumeSpec] = &[
    spec("cumulus-101", Split::Train, Kind::Cumulus(101)),
    spec("cumulus-102", Split::Train, Kind::Cumulus(102)),
    spec("cumulus-103", Split::Train, Kind::Cumulus(103)),
    spec("stratus-201", Split::Train, Kind::Stratus(201)),
    spec("stratus-202", Split::Train, Kind::Stratus(202)),
    spec("wispy-301", Split::Train, Kind::Wispy(301)),
    spec("wispy-302", Split::Train, Kind::Wispy(302)),
    spec("dense-core-401", Split::Train, Kind::DenseCore(401)),
    spec("dense-core-402", Split::Train, Kind::DenseCore(402)),
    spec("blurred-501", Split::Train, Kind::Augmented(501, 3, 0.0)),
    spec("noisy-502", Split::Train, Kind::Augmented(502, 0, 0.6)),
    spec("sphere", Split::Train, Kind::Shape(Shape::Sphere)),
    spec("box", Split::Train, Kind::Shape(Shape::Box)),
    spec("torus", Split::Train, Kind::Shape(Shape::Torus)),
    spec("shell", Split::Train, Kind::Shape(Shape::Shell)),
    spec("cumulus-104", Split::Validation, Kind::Cumulus(104)),
    spec("wispy-303", Split::Validation, Kind::Wispy(303)),
    spec("cumulus-1", Split::Test, Kind::Cumulus(1)),
    spec("cumulus-2", Split::Test, Kind::Cumulus(2)),
    spec("stratus-9", Split::Test, Kind::Stratus(9)),
    spec("model", Split::Test, Kind::Shape(Shape::Model)),
];

impl VolumeSpec {
    /// Builds the grid at `res^3` voxels (deterministic).
    pub fn build(&self, res: usize) -> DenseGrid {
        match self.kind {
            Kind::Cumulus(s) => procedural::cumulus(res, s),
            Kind::Stratus(s) => procedural::stratus(res, s),
            Kind::Wispy(s) => procedural::wispy(res, s),
            Kind::DenseCore(s) => procedural::dense_core(res, s),
            Kind::Augmented(s, blur, noise) => {
                procedural::augment(&procedural::cumulus(res, s), blur, noise, s)
            }
            Kind::Shape(s) => procedural::shape(s, res),
        }
    }

    /// Whether it is a cloud (the quality target differs for clouds and shapes).
    pub fn is_cloud(&self) -> bool {
        !matches!(self.kind, Kind::Shape(_))
    }
}

/// The volume called `name`.
pub fn by_name(name: &str) -> Option<&'static VolumeSpec> {
    ALL.iter().find(|v| v.name == name)
}

/// The volumes gen-data samples: training and validation, in a fixed order.
pub fn sampled() -> Vec<&'static VolumeSpec> {
    ALL.iter().filter(|v| v.split != Split::Test).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_test_volumes_are_not_sampled() {
        for (i, a) in ALL.iter().enumerate() {
            assert!(ALL[i + 1..].iter().all(|b| b.name != a.name), "{}", a.name);
        }
        assert!(sampled().iter().all(|v| v.split != Split::Test));
        assert!(ALL.iter().filter(|v| v.split == Split::Validation).count() >= 2);
    }
}
