//! The normalizer: a validated scenario written back with every default of docs/scenario.md
//! filled in (initial states, Θ̂(0), phases, centres of mass, the Omni's data, edge weights,
//! `d`, delays, the coupling table), so that what runs is exactly what is shown.
//!
//! A generated network stays a `[network]` table (its template robot's defaults filled in, the
//! seed written out): its fixed expansion ([`crate::generate`]) is what runs, the table stays
//! small at 10⁴ robots and sweeps can vary `network.n` or `network.seed`. [`expanded`] writes
//! the robots and edges out instead.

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
        if !rp.python {
            spec.controller.theta0 = Some(rp.theta0.clone());
            spec.controller.adapt = Some(rp.adapt);
        }
        spec.model = spec.model.with_defaults();
    }
    if let (Some(net), Some(first)) = (&mut out.network, plan.robots.first()) {
        let robot = &mut net.robot;
        robot.q0 = Some(robot.q0.clone().unwrap_or_else(|| vec![0.0; first.n]));
        robot.qd0 = Some(first.qd0.clone());
        if !first.python {
            robot.controller.theta0 = Some(first.theta0.clone());
            robot.controller.adapt = Some(first.adapt);
        }
        robot.model = robot.model.with_defaults();
    }
    for term in &mut out.trajectory.terms {
        if term.phase.is_none() {
            term.phase = Some(vec![0.0; term.amplitude.len()]);
        }
    }
    out
}

/// The normalized scenario with a `[network]` table replaced by the robots and edges it
/// generates (each robot the template with its own `q0`, each edge the template edge): a
/// document of the explicit format that runs bit-identically. Without a table, [`normalized`].
pub fn expanded(plan: &Plan) -> Scenario {
    let mut out = normalized(plan);
    let Some(net) = out.network.take() else {
        return out;
    };
    out.robots = plan
        .robots
        .iter()
        .map(|rp| {
            let mut spec = net.robot.clone();
            spec.q0 = Some(rp.q0.clone());
            spec
        })
        .collect();
    out.edges = plan
        .edges
        .iter()
        .map(|e| (e.key.clone(), net.edge.clone()))
        .collect();
    out
}
