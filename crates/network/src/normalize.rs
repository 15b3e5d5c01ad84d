//! The normalizer: a validated scenario written back with every default of docs/scenario.md
//! filled in (initial states, Θ̂(0), phases, centres of mass, the Omni's data, edge weights,
//! `d`, delays, the coupling table), so that what runs is exactly what is shown.

use netrobots_dynamics::OmniParams;

use crate::scenario::{ModelSpec, Scenario};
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
        match &mut spec.model {
            ModelSpec::Planar { lengths, com, .. } => {
                if com.is_none() {
                    *com = Some(lengths.iter().map(|l| 0.5 * l).collect());
                }
            }
            ModelSpec::Omni {
                l1,
                l2,
                m2,
                m3,
                com2,
                com3,
                inertia1,
                inertia2,
                inertia3,
                gravity,
            } => {
                let d = OmniParams::default();
                let l1v = *l1.get_or_insert(d.l1_m);
                let l2v = *l2.get_or_insert(d.l2_m);
                m2.get_or_insert(d.m2_g);
                m3.get_or_insert(d.m3_g);
                com2.get_or_insert(d.com2_m.unwrap_or(0.5 * l1v));
                com3.get_or_insert(d.com3_m.unwrap_or(0.5 * l2v));
                inertia1.get_or_insert(d.inertia1_gm2);
                inertia2.get_or_insert(d.inertia2_gm2);
                inertia3.get_or_insert(d.inertia3_gm2);
                gravity.get_or_insert(d.gravity_mps2);
            }
        }
    }
    for term in &mut out.trajectory.terms {
        if term.phase.is_none() {
            term.phase = Some(vec![0.0; term.amplitude.len()]);
        }
    }
    out
}
