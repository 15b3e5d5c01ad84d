//! The `ch5.*` presets for tests, benches and examples, read from the TOML files users run
//! (`python/netrobots/presets/`, the only copy) through the chapter's own reader,
//! [`validate_setpoint_value`]. A variant of a preset is an edit of its document before
//! validation, or of the built [`SetpointScenario`].

#![allow(dead_code)] // each test binary uses its own part

use netrobots_waves::SetpointScenario;
use netrobots_waves::doc::validate_setpoint_value;
use serde_json::Value;

macro_rules! preset_file {
    ($name:literal) => {
        (
            $name,
            include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../python/netrobots/presets/",
                $name,
                ".toml"
            )),
        )
    };
}

/// Every `ch5.*` preset: its name and its TOML text.
pub const PRESETS: [(&str, &str); 6] = [
    preset_file!("ch5.direct"),
    preset_file!("ch5.scattering"),
    preset_file!("ch5.scaled"),
    preset_file!("ch5.position_feedback"),
    preset_file!("ch5.position_feedback_fast"),
    preset_file!("ch5.position_feedback_1khz"),
];

/// The document of preset `name` (e.g. `"ch5.scattering"`) as a JSON-like value.
pub fn document(name: &str) -> Value {
    let (_, text) = PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no preset {name}"));
    toml::from_str(text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The physics of a (possibly edited) document.
pub fn scenario_of(doc: &Value) -> SetpointScenario {
    validate_setpoint_value(doc)
        .unwrap_or_else(|e| panic!("{e}"))
        .scenario()
        .clone()
}

/// The physics of preset `name`, as the TOML gives it.
pub fn preset(name: &str) -> SetpointScenario {
    scenario_of(&document(name))
}
