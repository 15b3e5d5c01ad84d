//! Delay models from their specs, and the one rule every channel's delay obeys in every
//! chapter ([`channel_delay`]): at least one step `dt` at all times, a rate `|dT/dt| < 1` (so
//! signals arrive in the order they were sent) and at most [`MAX_DELAY_STEPS`] steps of history.
//! The integrator checks the same (`Layout::check_step`) as an invariant of its own.

use netrobots_dde::{Delay, DelayModel};

use crate::MAX_DELAY_STEPS;
use crate::check::{finite, finite_vec, positive};
use crate::error::{SimError, show_vec};
use crate::spec::DelaySpec;

/// The delay of a channel at `path` (a `delay` table of the format), converted and checked
/// against the step `dt` (s); `None` for `{kind = "none"}` (a channel without delay).
///
/// ```
/// use netrobots_experiment::{delay::channel_delay, spec::DelaySpec};
/// let fast = DelaySpec::Sinusoid { mean: 0.5, amplitude: 0.4, omega: 3.0, phase: 0.0 };
/// let e = channel_delay("teleop.delay_master_to_slave", &fast, 1e-3).unwrap_err();
/// assert_eq!(e.path(), "teleop.delay_master_to_slave");
/// assert!(e.to_string().contains("|dT/dt|"));
/// let short = DelaySpec::Constant { value: 5e-4 };
/// assert!(channel_delay("edges.1->2.delay", &short, 1e-3).unwrap_err().to_string().contains("dt = 0.001"));
/// assert!(channel_delay("x", &DelaySpec::None, 1e-3).unwrap().is_none());
/// ```
pub fn channel_delay(path: &str, spec: &DelaySpec, dt: f64) -> Result<Option<Delay>, SimError> {
    let Some(d) = convert_delay(path, spec)? else {
        return Ok(None);
    };
    check_delay(&d, dt).map_err(|(value, reason)| SimError::invalid(path, value, reason))?;
    Ok(Some(d))
}

/// The rule itself, on a built delay: `Err((value, reason))` when it breaks it. The engines
/// that take a `Delay` from Rust callers (`netrobots_waves::SetpointScenario`) check with it too.
pub fn check_delay(d: &Delay, dt: f64) -> Result<(), (String, String)> {
    let (lo, hi, rate) = (d.min_delay_secs(), d.max_delay_secs(), d.max_rate());
    // A read exactly one step back lands on a stored node, so `T_min = dt` is allowed.
    if lo < dt * (1.0 - 1e-12) {
        return Err((
            format!("minimum {lo} s"),
            format!("a delay must be at least the step dt = {dt} s at all times"),
        ));
    }
    if rate >= 1.0 {
        return Err((
            format!("max |dT/dt| = {rate}"),
            "a delay's rate |dT/dt| must stay below 1 (signals must arrive in the order sent)"
                .into(),
        ));
    }
    if hi / dt > MAX_DELAY_STEPS {
        return Err((
            format!("maximum {hi} s"),
            format!("T_max / dt exceeds {MAX_DELAY_STEPS:.0e} steps of history"),
        ));
    }
    Ok(())
}

/// As [`channel_delay`] for a channel that must have a delay (Chapters 4 and 5: `why` says
/// which, for the message when the spec is `{kind = "none"}`).
pub fn required_channel_delay(
    path: &str,
    spec: &DelaySpec,
    dt: f64,
    why: &str,
) -> Result<Delay, SimError> {
    channel_delay(path, spec, dt)?.ok_or_else(|| SimError::invalid(path, "{kind = \"none\"}", why))
}

/// Converts a delay, checking it; `path` names the `delay` table.
pub fn convert_delay(path: &str, d: &DelaySpec) -> Result<Option<Delay>, SimError> {
    let bad =
        |e: netrobots_dde::DdeError, shown: String| SimError::invalid(path, shown, e.to_string());
    Ok(match d {
        DelaySpec::None => None,
        DelaySpec::Constant { value } => {
            positive(&format!("{path}.value"), *value)?;
            Some(Delay::constant(*value).map_err(|e| bad(e, value.to_string()))?)
        }
        DelaySpec::Sinusoid {
            mean,
            amplitude,
            omega,
            phase,
        } => {
            positive(&format!("{path}.mean"), *mean)?;
            finite(&format!("{path}.amplitude"), *amplitude)?;
            finite(&format!("{path}.omega"), *omega)?;
            finite(&format!("{path}.phase"), *phase)?;
            if amplitude.abs() >= *mean {
                return Err(SimError::invalid(
                    format!("{path}.amplitude"),
                    amplitude,
                    format!(
                        "|amplitude| must be below the mean {mean} so the delay stays positive"
                    ),
                ));
            }
            Some(
                Delay::sinusoid(*mean, *amplitude, *omega, *phase)
                    .map_err(|e| bad(e, amplitude.to_string()))?,
            )
        }
        DelaySpec::Table { times, values } => {
            if times.is_empty() {
                return Err(SimError::invalid(
                    format!("{path}.times"),
                    "[]",
                    "needs at least one time",
                ));
            }
            finite_vec(
                &format!("{path}.values"),
                values,
                times.len(),
                "one per time",
            )?;
            for (i, t) in times.iter().enumerate() {
                finite(&format!("{path}.times.{i}"), *t)?;
                if i > 0 && *t <= times[i - 1] {
                    return Err(SimError::invalid(
                        format!("{path}.times.{i}"),
                        t,
                        "times must be strictly increasing",
                    ));
                }
            }
            for (i, v) in values.iter().enumerate() {
                positive(&format!("{path}.values.{i}"), *v)?;
            }
            Some(
                Delay::piecewise_linear(times.clone(), values.clone())
                    .map_err(|e| bad(e, show_vec(values)))?,
            )
        }
        DelaySpec::Sum { terms } => {
            if terms.is_empty() {
                return Err(SimError::invalid(
                    format!("{path}.terms"),
                    "[]",
                    "a sum needs at least one term",
                ));
            }
            let mut parts = Vec::with_capacity(terms.len());
            for (k, t) in terms.iter().enumerate() {
                let p = format!("{path}.terms.{k}");
                match convert_delay(&p, t)? {
                    Some(d) => parts.push(d),
                    None => {
                        return Err(SimError::invalid(
                            p,
                            "none",
                            "a term of a sum must be a delay",
                        ));
                    }
                }
            }
            Some(Delay::sum(parts).map_err(|e| bad(e, "sum".into()))?)
        }
    })
}
