//! Field checks shared by every document's validation (each error names the field path and
//! the value), and the storage-function metrics every chapter reports.

use crate::error::{SimError, show_vec};
use crate::spec::{Gain, HumanSpec, IntegratorSpec};
use crate::{MAX_RECORDED_FLOATS, MAX_STEPS};

pub fn finite(path: &str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SimError::invalid(path, x, "must be finite"))
    }
}

pub fn positive(path: &str, x: f64) -> Result<f64, SimError> {
    finite(path, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(SimError::invalid(path, x, "must be positive"))
    }
}

pub fn non_negative(path: &str, x: f64) -> Result<f64, SimError> {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(SimError::invalid(path, x, "must be non-negative"))
    }
}

/// The `[integrator]` table as the integrator's error control (`None`: the fixed step),
/// each bad value refused naming `{path}.rtol` and so on.
pub fn tolerance(
    path: &str,
    spec: Option<&IntegratorSpec>,
) -> Result<Option<netrobots_dde::Tolerance>, SimError> {
    let Some(spec) = spec else { return Ok(None) };
    let field = |f: &str| format!("{path}.{f}");
    let Some(rtol) = spec.rtol else {
        for (name, v) in [
            ("atol", spec.atol),
            ("max_step", spec.max_step),
            ("min_step", spec.min_step),
        ] {
            if let Some(v) = v {
                return Err(SimError::invalid(
                    field(name),
                    v,
                    "applies with error control only: give integrator.rtol too",
                ));
            }
        }
        return Ok(None);
    };
    positive(&field("rtol"), rtol)?;
    if !(1e-13..=1.0).contains(&rtol) {
        return Err(SimError::invalid(
            field("rtol"),
            rtol,
            "must be between 1e-13 (rounding) and 1",
        ));
    }
    let atol = positive(&field("atol"), spec.atol.unwrap_or(rtol))?;
    let mut tol = netrobots_dde::Tolerance::new(rtol, atol);
    if let Some(h) = spec.max_step {
        tol.max_step_secs = positive(&field("max_step"), h)?;
    }
    if let Some(h) = spec.min_step {
        positive(&field("min_step"), h)?;
        if h > tol.max_step_secs {
            return Err(SimError::invalid(
                field("min_step"),
                h,
                "must not exceed integrator.max_step",
            ));
        }
        tol.min_step_secs = h;
    }
    Ok(Some(tol))
}

/// A vector of exactly `len` finite entries (`what` says what one entry is, for the message).
pub fn finite_vec(path: &str, v: &[f64], len: usize, what: &str) -> Result<Vec<f64>, SimError> {
    if v.len() != len {
        return Err(SimError::invalid(
            path,
            show_vec(v),
            format!("must have {len} entries ({what}), has {}", v.len()),
        ));
    }
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{path}.{i}"), *x)?;
    }
    Ok(v.to_vec())
}

/// A diagonal gain of `len` entries (a scalar is repeated), each > 0 (`strict`) or ≥ 0.
pub fn gain(
    path: &str,
    g: &Gain,
    len: usize,
    what: &str,
    strict: bool,
) -> Result<Vec<f64>, SimError> {
    let Some(v) = g.diagonal(len) else {
        return Err(SimError::invalid(
            path,
            show_vec(g.entries()),
            format!(
                "must be a number or have {len} entries ({what}), has {}",
                g.entries().len()
            ),
        ));
    };
    for (i, x) in g.entries().iter().enumerate() {
        let p = match g {
            Gain::Scalar(_) => path.to_owned(),
            Gain::Diagonal(_) => format!("{path}.{i}"),
        };
        if strict {
            positive(&p, *x)?;
        } else {
            non_negative(&p, *x)?;
        }
    }
    Ok(v)
}

/// The time span every document has: `t_final > 0`, `0 < dt ≤ t_final`, at most
/// [`MAX_STEPS`] steps, `record_every ≥ 1`. Returns the number of steps `t_final / dt`.
pub fn time_span(t_final: f64, dt: f64, record_every: u64) -> Result<f64, SimError> {
    positive("t_final", t_final)?;
    positive("dt", dt)?;
    if dt > t_final {
        return Err(SimError::invalid(
            "dt",
            dt,
            format!("must not exceed t_final = {t_final}"),
        ));
    }
    let steps = t_final / dt;
    if steps > MAX_STEPS {
        return Err(SimError::invalid(
            "dt",
            dt,
            format!(
                "t_final / dt = {steps:.3e} steps exceeds the limit {MAX_STEPS:.0e}: a shorter t_final or a larger dt"
            ),
        ));
    }
    if record_every == 0 {
        return Err(SimError::invalid("record_every", 0, "must be at least 1"));
    }
    Ok(steps)
}

/// Warnings for input that is legal but almost certainly a mistake, common to every chapter:
/// a recording so sparse that the metrics computed from it (peaks, finals, convergence times)
/// are that coarse, and delays (`(path, T_max)`) as long as the run, so nothing sent arrives.
pub fn careless_warnings(
    t_final: f64,
    dt: f64,
    record_every: u64,
    delays: &[(String, f64)],
) -> Vec<String> {
    let mut w = Vec::new();
    let samples = (t_final / dt) / record_every as f64;
    if samples < MIN_SAMPLES {
        w.push(format!(
            "record_every = {record_every} keeps only {:.0} samples of the run: metrics read from \
             the recording (peaks, final values, time_to_converge) are that coarse; record more \
             often for them",
            samples.floor() + 1.0
        ));
    }
    for (path, t_max) in delays {
        if *t_max >= t_final {
            w.push(format!(
                "{path}: the delay reaches {t_max} s, not shorter than t_final = {t_final} s: \
                 part of what is sent never arrives within the run"
            ));
        }
    }
    w
}

/// Fewer recorded samples than this draw a warning ([`careless_warnings`]).
pub const MIN_SAMPLES: f64 = 100.0;

/// The memory a run's recording will take, checked before anything is allocated: `samples`
/// recorded times of `per_sample` numbers each, at most [`MAX_RECORDED_FLOATS`] in all. The
/// message says how much it would be and what to change.
pub fn recording_size(samples: f64, per_sample: usize, record_every: u64) -> Result<(), SimError> {
    let floats = samples * per_sample as f64;
    if floats > MAX_RECORDED_FLOATS {
        return Err(SimError::invalid(
            "record_every",
            record_every,
            format!(
                "the recording would hold {floats:.3e} numbers ({:.0} MB; the limit is \
                 {MAX_RECORDED_FLOATS:.0e} numbers): record less often (a larger record_every) \
                 or simulate a shorter t_final",
                floats * 8.0 / 1e6
            ),
        ));
    }
    Ok(())
}

/// A torque time table (`path.times`, `path.values`): at least one time, finite and strictly
/// increasing, one row of `n` finite values per time.
pub fn torque_table(path: &str, h: &HumanSpec, n: usize) -> Result<(), SimError> {
    if h.times.is_empty() {
        return Err(SimError::invalid(
            format!("{path}.times"),
            "[]",
            "needs at least one time",
        ));
    }
    if h.values.len() != h.times.len() {
        return Err(SimError::invalid(
            format!("{path}.values"),
            format!("{} rows", h.values.len()),
            format!("must have one row per time ({})", h.times.len()),
        ));
    }
    for (i, t) in h.times.iter().enumerate() {
        finite(&format!("{path}.times.{i}"), *t)?;
        if i > 0 && *t <= h.times[i - 1] {
            return Err(SimError::invalid(
                format!("{path}.times.{i}"),
                t,
                "times must be strictly increasing",
            ));
        }
    }
    for (i, row) in h.values.iter().enumerate() {
        finite_vec(
            &format!("{path}.values.{i}"),
            row,
            n,
            "one torque per joint",
        )?;
    }
    Ok(())
}

/// The largest rise of a storage function over any earlier value, `max_t (V(t) − min_{s≤t} V(s))`
/// (0 for a non-increasing one; non-finite samples are skipped).
pub fn max_rise(v: &[f64]) -> f64 {
    let mut lowest = f64::INFINITY;
    let mut rise: f64 = 0.0;
    for &x in v.iter().filter(|x| x.is_finite()) {
        lowest = lowest.min(x);
        rise = rise.max(x - lowest);
    }
    rise
}

/// `max_t V(t) / V(0)` (NaN when `V(0) ≤ 0`).
pub fn max_over_initial(v: &[f64]) -> f64 {
    let v0 = v.first().copied().unwrap_or(f64::NAN);
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if v0 > 0.0 { m / v0 } else { f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rise_is_measured_from_the_lowest_earlier_value() {
        assert_eq!(max_rise(&[3.0, 2.0, 2.5, 1.0, 1.75]), 0.75);
        assert_eq!(max_rise(&[3.0, 2.0, 1.0]), 0.0);
        assert_eq!(max_rise(&[1.0, f64::NAN, 1.5]), 0.5);
        assert_eq!(max_over_initial(&[2.0, 3.0, 1.0]), 1.5);
    }

    #[test]
    fn a_recording_too_large_says_how_large_and_what_to_change() {
        // 1e7 samples of 5 numbers: 5e7 numbers of 8 bytes, 400 MB, over the 4e7 limit.
        let e = recording_size(1e7, 5, 1).unwrap_err();
        assert_eq!(e.path(), "record_every");
        let msg = e.to_string();
        assert!(
            msg.contains("400 MB") && msg.contains("a larger record_every"),
            "{msg}"
        );
        assert!(recording_size(1e7, 4, 1).is_ok());
    }

    #[test]
    fn careless_input_is_named() {
        // 20 s at 1 ms recorded every 1e6 steps: one sample (t = 0) of 20 000 steps.
        let w = careless_warnings(20.0, 1e-3, 1_000_000, &[]);
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("only 1 samples"), "{w:?}");
        // A 500 s delay in a 20 s run.
        let w = careless_warnings(20.0, 1e-3, 10, &[("setpoint.delay_forward".into(), 500.0)]);
        assert_eq!(w.len(), 1);
        assert!(w[0].starts_with("setpoint.delay_forward: "), "{w:?}");
        // The presets' settings: 2 000 samples, delays far shorter than the run.
        assert!(careless_warnings(20.0, 1e-3, 10, &[("d".into(), 0.3)]).is_empty());
    }

    #[test]
    fn gains_name_the_entry() {
        let g = Gain::Diagonal(vec![1.0, -2.0]);
        let e = gain("K", &g, 2, "one per joint", true).unwrap_err();
        assert_eq!(e.path(), "K.1");
        assert!(gain("K", &Gain::Scalar(0.0), 3, "x", false).is_ok());
        assert_eq!(
            finite_vec("q0", &[1.0], 2, "one per joint")
                .unwrap_err()
                .path(),
            "q0"
        );
    }
}
