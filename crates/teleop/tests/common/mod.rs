//! The `ch4.*` presets (Section 4.5) for tests and benches, read from the TOML files users run
//! (`python/netrobots/presets/`, the only copy) through the chapter's own reader,
//! [`validate_teleop_value`]. A variant of a preset is an edit of its document before
//! validation (the uncertainty case, the final time), or of the built [`TeleopScenario`].

#![allow(dead_code)] // each test binary uses its own part

use std::sync::Arc;

use netrobots_dynamics::Robot;
use netrobots_teleop::TeleopScenario;
use netrobots_teleop::doc::validate_teleop_value;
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

/// Every Section 4.5 `ch4.*` preset: its name and its TOML text (not `ch4.teleop_wall_packets`,
/// `ch4.teleop_wall` over packet links: tests/test_teleop_links.py).
pub const PRESETS: [(&str, &str); 6] = [
    preset_file!("ch4.teleop_damping"),
    preset_file!("ch4.teleop_damping_1khz"),
    preset_file!("ch4.teleop_joint_limits"),
    preset_file!("ch4.teleop_obstacle"),
    preset_file!("ch4.teleop_obstacle_off"),
    preset_file!("ch4.teleop_wall"),
];

/// The dynamic uncertainty of a run (Section 4.5 runs each preset under one or both).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Uncertainty {
    /// The printed Θ(0) and Γ_1 = 0.75 I_5, Γ_2 = 0.75 I_9, adaptive: the robots' `adapt`,
    /// `Gamma`, `theta0` and `theta0_convention` of `ch4.teleop_damping`, the preset that
    /// prints them.
    Printed,
    /// Exact parameters, no adaptation (Theorem 4.3's setting): `adapt = false`, `theta0`
    /// omitted (the model's true Θ).
    Known,
}

const ADAPTATION_KEYS: [&str; 4] = ["adapt", "Gamma", "theta0", "theta0_convention"];

/// The document of preset `name` (e.g. `"ch4.teleop_wall"`) as a JSON-like value.
pub fn document(name: &str) -> Value {
    let (_, text) = PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no preset {name}"));
    toml::from_str(text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Sets both robots of `doc` to the uncertainty case `u`.
pub fn set_uncertainty(doc: &mut Value, u: Uncertainty) {
    let printed = document("ch4.teleop_damping");
    for (i, robot) in doc["robots"]
        .as_array_mut()
        .expect("robots")
        .iter_mut()
        .enumerate()
    {
        let robot = robot.as_object_mut().expect("a robot table");
        for key in ADAPTATION_KEYS {
            robot.remove(key);
        }
        match u {
            Uncertainty::Known => {
                robot.insert("adapt".into(), Value::Bool(false));
            }
            Uncertainty::Printed => {
                for key in ADAPTATION_KEYS {
                    if let Some(v) = printed["robots"][i].get(key) {
                        robot.insert(key.into(), v.clone());
                    }
                }
            }
        }
    }
}

/// The physics of a (possibly edited) document.
pub fn scenario_of(doc: &Value) -> TeleopScenario {
    validate_teleop_value(doc)
        .unwrap_or_else(|e| panic!("{e}"))
        .scenario()
        .clone()
}

/// Preset `name` under uncertainty `u`, run to `t_final_secs`.
pub fn preset(name: &str, u: Uncertainty, t_final_secs: f64) -> TeleopScenario {
    let mut doc = document(name);
    set_uncertainty(&mut doc, u);
    doc["t_final"] = Value::from(t_final_secs);
    scenario_of(&doc)
}

/// The Section 4.5 master (2-link), as the presets give it.
pub fn master_arm() -> Arc<dyn Robot> {
    preset("ch4.teleop_damping", Uncertainty::Known, 1.0)
        .master
        .robot
        .to_robot()
}

/// The Section 4.5 slave (3-link), as the presets give it.
pub fn slave_arm() -> Arc<dyn Robot> {
    preset("ch4.teleop_damping", Uncertainty::Known, 1.0)
        .slave
        .robot
        .to_robot()
}
