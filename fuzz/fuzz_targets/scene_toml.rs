#![no_main]
//! Arbitrary text as a scene file: an error or a valid scene, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(scene) = mrpnn_scene::Scene::from_toml(text, None) {
            scene.validate().expect("a parsed scene is valid");
        }
    }
});
