//! The normalizer: a validated scenario written back with every default of docs/scenario.md
//! filled in (initial states, Θ̂(0), phases, centres of mass, the Omni's data, edge weights,
//! `d`, delays, the coupling table), so that what runs is exactly what is shown.

use crate::scenario::Scenario;
use crate::validate::{Plan, validate};
use netrobots_experiment::SimError;

/// Reads and validates a JSON-like value.
pub fn validate_value(value: &serde_json::Value) -> Result<Plan, SimError> {
    validate(&Scenario::from_value(value)?)
}

/// Validates `sc` and returns it with every default filled in.
pub fn normalize(sc: &Scenario) -> Result<Scenario, SimError> {
    let plan = validate(sc)?;
    Ok(normalized(&plan))
}

/// The plan's scenario with every default filled in.
pub fn normalized(plan: &Plan) -> Scenario {
    let mut out = plan.scenario.clone();
    for (spec, rp) in out.robots.iter_mut().zip(&plan.robots) {
        spec.q0 = Some(rp.q0.clone());
        spec.qd0 = Some(rp.qd0.clone());
        spec.controller.theta0 = Some(rp.theta0.clone());
        spec.model = spec.model.with_defaults();
    }
    for term in &mut out.trajectory.terms {
        if term.phase.is_none() {
            term.phase = Some(vec![0.0; term.amplitude.len()]);
        }
    }
    out
}
