//! The volumes of the data set, by name: the training families (procedural clouds of several
//! generators, augmented clouds and analytic shapes), the validation volumes the trainer holds
//! out (from the training families), and the test volumes, which gen-data never samples (the
//! quality table uses them): test volumes of the training families, and whole families no
//! training volume comes from (held-out families: cellular cumulus and plumes).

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
    Ridged(u64),
    Deck(u64),
    Fragments(u64),
    Eroded(u64),
    Towers(u64),
    Anvil(u64),
    Warped(u64),
    LevelSet(u64),
    /// Held-out family.
    Cellular(u64),
    /// Held-out family.
    Plume(u64),
    /// Cumulus with blur passes and noise mixing (the paper's augmentation).
    Augmented(u64, u32, f32),
    /// Another family's cloud with its density raised to a power (`procedural::remap`).
    Remapped(&'static Kind, f32),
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
    // Generators made differently (after the first data sets, which sample the volumes above:
    // training/EXPERIMENTS.md names them).
    spec("ridged-601", Split::Train, Kind::Ridged(601)),
    spec("ridged-602", Split::Train, Kind::Ridged(602)),
    spec("deck-701", Split::Train, Kind::Deck(701)),
    spec("deck-702", Split::Train, Kind::Deck(702)),
    spec("fragments-801", Split::Train, Kind::Fragments(801)),
    spec("fragments-802", Split::Train, Kind::Fragments(802)),
    spec("eroded-901", Split::Train, Kind::Eroded(901)),
    spec("eroded-902", Split::Train, Kind::Eroded(902)),
    // Validation from every training family (with cumulus-104 and wispy-303 above).
    spec("stratus-203", Split::Validation, Kind::Stratus(203)),
    spec("dense-core-403", Split::Validation, Kind::DenseCore(403)),
    spec("ridged-603", Split::Validation, Kind::Ridged(603)),
    spec("deck-703", Split::Validation, Kind::Deck(703)),
    spec("fragments-803", Split::Validation, Kind::Fragments(803)),
    spec("eroded-903", Split::Validation, Kind::Eroded(903)),
    // Held-out families: no training or validation volume comes from these generators.
    spec("cellular-1", Split::Test, Kind::Cellular(1)),
    spec("cellular-2", Split::Test, Kind::Cellular(2)),
    spec("plume-1", Split::Test, Kind::Plume(1)),
    spec("plume-2", Split::Test, Kind::Plume(2)),
    // More seeds of the training families (the `more-seeds` set): sampled only when named, so
    // the default list, and the data sets of training/EXPERIMENTS.md made from it, stay what they were.
    spec("cumulus-105", Split::Train, Kind::Cumulus(105)),
    spec("cumulus-106", Split::Train, Kind::Cumulus(106)),
    spec("cumulus-107", Split::Train, Kind::Cumulus(107)),
    spec("stratus-204", Split::Train, Kind::Stratus(204)),
    spec("stratus-205", Split::Train, Kind::Stratus(205)),
    spec("stratus-206", Split::Train, Kind::Stratus(206)),
    spec("wispy-304", Split::Train, Kind::Wispy(304)),
    spec("wispy-305", Split::Train, Kind::Wispy(305)),
    spec("wispy-306", Split::Train, Kind::Wispy(306)),
    spec("dense-core-404", Split::Train, Kind::DenseCore(404)),
    spec("dense-core-405", Split::Train, Kind::DenseCore(405)),
    spec("dense-core-406", Split::Train, Kind::DenseCore(406)),
    spec("blurred-503", Split::Train, Kind::Augmented(503, 2, 0.0)),
    spec("noisy-504", Split::Train, Kind::Augmented(504, 1, 0.4)),
    spec("ridged-604", Split::Train, Kind::Ridged(604)),
    spec("ridged-605", Split::Train, Kind::Ridged(605)),
    spec("ridged-606", Split::Train, Kind::Ridged(606)),
    spec("deck-704", Split::Train, Kind::Deck(704)),
    spec("deck-705", Split::Train, Kind::Deck(705)),
    spec("deck-706", Split::Train, Kind::Deck(706)),
    spec("fragments-804", Split::Train, Kind::Fragments(804)),
    spec("fragments-805", Split::Train, Kind::Fragments(805)),
    spec("fragments-806", Split::Train, Kind::Fragments(806)),
    spec("eroded-904", Split::Train, Kind::Eroded(904)),
    spec("eroded-905", Split::Train, Kind::Eroded(905)),
    spec("eroded-906", Split::Train, Kind::Eroded(906)),
    // Edge profiles the generators above do not make (the `remapped` set): density^0.35 gives
    // a hard edge with the interior's variation kept, density^2.5 a wide faint fringe.
    spec(
        "sharp-cumulus-108",
        Split::Train,
        sharp(&Kind::Cumulus(108)),
    ),
    spec("sharp-wispy-307", Split::Train, sharp(&Kind::Wispy(307))),
    spec("sharp-ridged-607", Split::Train, sharp(&Kind::Ridged(607))),
    spec(
        "sharp-fragments-807",
        Split::Train,
        sharp(&Kind::Fragments(807)),
    ),
    spec("sharp-eroded-907", Split::Train, sharp(&Kind::Eroded(907))),
    spec(
        "sharp-dense-core-407",
        Split::Train,
        sharp(&Kind::DenseCore(407)),
    ),
    spec(
        "sharp-stratus-207",
        Split::Train,
        sharp(&Kind::Stratus(207)),
    ),
    spec("sharp-deck-707", Split::Train, sharp(&Kind::Deck(707))),
    spec("soft-cumulus-109", Split::Train, soft(&Kind::Cumulus(109))),
    spec("soft-wispy-308", Split::Train, soft(&Kind::Wispy(308))),
    spec("soft-ridged-608", Split::Train, soft(&Kind::Ridged(608))),
    spec(
        "soft-fragments-808",
        Split::Train,
        soft(&Kind::Fragments(808)),
    ),
    spec(
        "sharp-cumulus-110",
        Split::Validation,
        sharp(&Kind::Cumulus(110)),
    ),
    // Four more generators made differently (the `new-families` set): towering cumulus,
    // anvils, twice domain-warped fBm and level-set clouds, four training seeds and one
    // validation volume each.
    spec("towers-1001", Split::Train, Kind::Towers(1001)),
    spec("towers-1002", Split::Train, Kind::Towers(1002)),
    spec("towers-1003", Split::Train, Kind::Towers(1003)),
    spec("towers-1004", Split::Train, Kind::Towers(1004)),
    spec("towers-1005", Split::Validation, Kind::Towers(1005)),
    spec("anvil-1101", Split::Train, Kind::Anvil(1101)),
    spec("anvil-1102", Split::Train, Kind::Anvil(1102)),
    spec("anvil-1103", Split::Train, Kind::Anvil(1103)),
    spec("anvil-1104", Split::Train, Kind::Anvil(1104)),
    spec("anvil-1105", Split::Validation, Kind::Anvil(1105)),
    spec("warped-1201", Split::Train, Kind::Warped(1201)),
    spec("warped-1202", Split::Train, Kind::Warped(1202)),
    spec("warped-1203", Split::Train, Kind::Warped(1203)),
    spec("warped-1204", Split::Train, Kind::Warped(1204)),
    spec("warped-1205", Split::Validation, Kind::Warped(1205)),
    spec("level-set-1301", Split::Train, Kind::LevelSet(1301)),
    spec("level-set-1302", Split::Train, Kind::LevelSet(1302)),
    spec("level-set-1303", Split::Train, Kind::LevelSet(1303)),
    spec("level-set-1304", Split::Train, Kind::LevelSet(1304)),
    spec("level-set-1305", Split::Validation, Kind::LevelSet(1305)),
];

/// `base` with a hard edge: its density raised to the power 0.35.
const fn sharp(base: &'static Kind) -> Kind {
    Kind::Remapped(base, 0.35)
}

/// `base` with a wide, faint fringe: its density raised to the power 2.5.
const fn soft(base: &'static Kind) -> Kind {
    Kind::Remapped(base, 2.5)
}

/// The first volume of the `more-seeds` set in [`ALL`].
const MORE_SEEDS_FROM: &str = "cumulus-105";
/// The first volume of the `remapped` set in [`ALL`].
const REMAPPED_FROM: &str = "sharp-cumulus-108";
/// The first volume of the `new-families` set in [`ALL`]: it and every volume after it.
const NEW_FAMILIES_FROM: &str = "towers-1001";

/// The `more-seeds` set: three more seeds of every cloud family trained on and two more
/// augmented clouds (26 training volumes, data set v9 of training/EXPERIMENTS.md).
pub fn more_seeds() -> Vec<&'static VolumeSpec> {
    ALL[position(MORE_SEEDS_FROM)..position(REMAPPED_FROM)]
        .iter()
        .collect()
}

/// The `remapped` set: clouds of the training families with their density raised to a power,
/// for edge profiles the generators do not make (12 training volumes and 1 validation volume,
/// data set v10 of training/EXPERIMENTS.md).
pub fn remapped() -> Vec<&'static VolumeSpec> {
    ALL[position(REMAPPED_FROM)..position(NEW_FAMILIES_FROM)]
        .iter()
        .collect()
}

/// The `new-families` set: four generator families no other set samples (towering cumulus,
/// anvils, domain-warped fBm, level-set clouds), 16 training and 4 validation volumes (data
/// set v11 of training/EXPERIMENTS.md).
pub fn new_families() -> Vec<&'static VolumeSpec> {
    ALL[position(NEW_FAMILIES_FROM)..].iter().collect()
}

/// Where the volume called `name` is in [`ALL`].
fn position(name: &str) -> usize {
    ALL.iter().position(|v| v.name == name).expect("listed")
}

/// The volumes of a named set (`first-data-sets`, `more-seeds`, `remapped`, `new-families`) by
/// name; `None` for any other.
pub fn named_set(name: &str) -> Option<Vec<&'static str>> {
    match name {
        "first-data-sets" => Some(FIRST_DATA_SETS.to_vec()),
        "more-seeds" => Some(more_seeds().iter().map(|v| v.name).collect()),
        "remapped" => Some(remapped().iter().map(|v| v.name).collect()),
        "new-families" => Some(new_families().iter().map(|v| v.name).collect()),
        _ => None,
    }
}

/// The volumes the first data sets (v1, v2 of training/EXPERIMENTS.md) sampled, in their order: what
/// `sampled()` gave before the generators made differently were added.
pub const FIRST_DATA_SETS: &[&str] = &[
    "cumulus-101",
    "cumulus-102",
    "cumulus-103",
    "stratus-201",
    "stratus-202",
    "wispy-301",
    "wispy-302",
    "dense-core-401",
    "dense-core-402",
    "blurred-501",
    "noisy-502",
    "sphere",
    "box",
    "torus",
    "shell",
    "cumulus-104",
    "wispy-303",
];

impl Kind {
    fn build(&self, res: usize) -> DenseGrid {
        match *self {
            Kind::Cumulus(s) => procedural::cumulus(res, s),
            Kind::Stratus(s) => procedural::stratus(res, s),
            Kind::Wispy(s) => procedural::wispy(res, s),
            Kind::DenseCore(s) => procedural::dense_core(res, s),
            Kind::Ridged(s) => procedural::ridged(res, s),
            Kind::Deck(s) => procedural::deck(res, s),
            Kind::Fragments(s) => procedural::fragments(res, s),
            Kind::Eroded(s) => procedural::eroded(res, s),
            Kind::Towers(s) => procedural::towers(res, s),
            Kind::Anvil(s) => procedural::anvil(res, s),
            Kind::Warped(s) => procedural::warped(res, s),
            Kind::LevelSet(s) => procedural::level_set(res, s),
            Kind::Cellular(s) => procedural::cellular(res, s),
            Kind::Plume(s) => procedural::plume(res, s),
            Kind::Augmented(s, blur, noise) => {
                procedural::augment(&procedural::cumulus(res, s), blur, noise, s)
            }
            Kind::Remapped(base, exponent) => procedural::remap(&base.build(res), exponent),
            Kind::Shape(s) => procedural::shape(s, res),
        }
    }
}

impl VolumeSpec {
    /// Builds the grid at `res^3` voxels (deterministic).
    pub fn build(&self, res: usize) -> DenseGrid {
        self.kind.build(res)
    }

    /// Whether it is a cloud (the quality target differs for clouds and shapes).
    pub fn is_cloud(&self) -> bool {
        !matches!(self.kind, Kind::Shape(_))
    }

    /// Whether its generator is a held-out family: no volume gen-data samples comes from it.
    pub fn is_held_out_family(&self) -> bool {
        matches!(self.kind, Kind::Cellular(_) | Kind::Plume(_))
    }

    /// The generator family (the name without its seed).
    pub fn family(&self) -> &'static str {
        match self.kind {
            Kind::Cumulus(_) => "cumulus",
            Kind::Stratus(_) => "stratus",
            Kind::Wispy(_) => "wispy",
            Kind::DenseCore(_) => "dense-core",
            Kind::Ridged(_) => "ridged",
            Kind::Deck(_) => "deck",
            Kind::Fragments(_) => "fragments",
            Kind::Eroded(_) => "eroded",
            Kind::Towers(_) => "towers",
            Kind::Anvil(_) => "anvil",
            Kind::Warped(_) => "warped",
            Kind::LevelSet(_) => "level-set",
            Kind::Cellular(_) => "cellular",
            Kind::Plume(_) => "plume",
            Kind::Augmented(..) => "augmented",
            Kind::Remapped(..) => "remapped",
            Kind::Shape(_) => "shapes",
        }
    }
}

/// The volume called `name`.
pub fn by_name(name: &str) -> Option<&'static VolumeSpec> {
    ALL.iter().find(|v| v.name == name)
}

/// The volumes gen-data samples by default: training and validation, in a fixed order, less
/// the `more-seeds` and `remapped` sets (named to sample them).
pub fn sampled() -> Vec<&'static VolumeSpec> {
    ALL[..position(MORE_SEEDS_FROM)]
        .iter()
        .filter(|v| v.split != Split::Test)
        .collect()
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

    #[test]
    fn held_out_families_are_never_sampled_and_every_training_family_has_validation() {
        let held_out: Vec<&str> = ALL
            .iter()
            .filter(|v| v.is_held_out_family())
            .map(|v| v.family())
            .collect();
        assert!(
            held_out
                .iter()
                .collect::<std::collections::HashSet<_>>()
                .len()
                >= 2
        );
        for v in sampled() {
            assert!(!held_out.contains(&v.family()), "{} is sampled", v.name);
        }
        // Every cloud family trained on has a validation volume (augmented and shapes are
        // variations of the cumulus and analytic, validated through it and the test table).
        for v in ALL
            .iter()
            .filter(|v| v.split == Split::Train && v.is_cloud())
        {
            let family = v.family();
            if family == "augmented" {
                continue;
            }
            assert!(
                ALL.iter()
                    .any(|w| w.split == Split::Validation && w.family() == family),
                "no validation volume of {family}"
            );
        }
        assert_eq!(
            sampled().len(),
            31,
            "the default list of data sets v7 and v8"
        );
        for name in FIRST_DATA_SETS {
            assert!(
                by_name(name).is_some_and(|v| v.split != Split::Test),
                "{name}"
            );
        }
    }

    #[test]
    fn named_sets_list_known_volumes_outside_the_default() {
        let more = named_set("more-seeds").expect("named");
        assert_eq!(more.len(), 26);
        let default: Vec<&str> = sampled().iter().map(|v| v.name).collect();
        for name in &more {
            assert!(
                by_name(name).is_some_and(|v| v.split == Split::Train && v.is_cloud()),
                "{name}"
            );
            assert!(!default.contains(name), "{name} is in the default list");
        }
        let remapped = named_set("remapped").expect("named");
        assert_eq!(remapped.len(), 13);
        for name in &remapped {
            let v = by_name(name).expect("listed");
            assert!(v.split != Split::Test && v.family() == "remapped", "{name}");
            assert!(!default.contains(name) && !more.contains(name), "{name}");
        }
        let new = named_set("new-families").expect("named");
        assert_eq!(new.len(), 20);
        for name in &new {
            let v = by_name(name).expect("listed");
            assert!(v.split != Split::Test && v.is_cloud(), "{name}");
            assert!(
                !default.contains(name) && !more.contains(name) && !remapped.contains(name),
                "{name}"
            );
            // A family of its own: no volume outside the set comes from its generator.
            assert!(
                ALL.iter()
                    .filter(|w| w.family() == v.family())
                    .all(|w| new.contains(&w.name)),
                "{name}"
            );
        }
        assert_eq!(named_set("first-data-sets").map(|s| s.len()), Some(17));
        assert_eq!(named_set("cumulus-101"), None);
    }

    #[test]
    fn every_volume_builds_with_density_in_it() {
        for v in ALL {
            let g = v.build(32);
            let filled = g.data().iter().filter(|d| **d > 0.01).count();
            assert!(filled > 32, "{}: {filled} voxels above 0.01", v.name);
            assert!(
                g.data()
                    .iter()
                    .all(|d| d.is_finite() && *d >= 0.0 && *d <= 1.0)
            );
        }
    }
}
