//! Robot models built from their specs (`robots.<i>.model`), every error naming the field.

use std::ops::Deref;
use std::sync::Arc;

use netrobots_dynamics::{Omni, OmniParams, PlanarArm, PlanarArmParams, PlanarPose, Robot};

use crate::error::SimError;
use crate::spec::ModelSpec;

/// A robot model built from its spec, still of its concrete type.
pub enum BuiltModel {
    /// A planar arm.
    Planar(PlanarArm),
    /// The PHANToM Omni.
    Omni(Omni),
}

/// Builds the model of `robots.<i>.model` (defaults of [`OmniParams::default`] for the Omni's
/// unset fields); model errors name `robots.<i>.model.<field>`.
pub fn build_concrete_model(i: usize, spec: &ModelSpec) -> Result<BuiltModel, SimError> {
    build_concrete_model_at(&format!("robots.{i}.model"), spec)
}

/// [`build_concrete_model`] for a model table at any path (`network.robot.model`, the template
/// robot of a generated network): errors name `<path>.<field>`.
pub fn build_concrete_model_at(path: &str, spec: &ModelSpec) -> Result<BuiltModel, SimError> {
    let map = |e: netrobots_dynamics::ModelError| match &e {
        netrobots_dynamics::ModelError::Invalid { value, reason, .. } => SimError::Invalid {
            path: e.path_in(path),
            value: value.clone(),
            reason: reason.clone(),
        },
    };
    let built = match spec {
        ModelSpec::Planar {
            lengths,
            masses,
            inertias,
            com,
            gravity,
            gravity_direction,
        } => BuiltModel::Planar(
            PlanarArm::new(PlanarArmParams {
                lengths_m: lengths.clone(),
                masses_kg: masses.clone(),
                inertias_kgm2: inertias.clone(),
                com_m: com.clone(),
                gravity_mps2: *gravity,
                gravity_direction: *gravity_direction,
            })
            .map_err(map)?,
        ),
        ModelSpec::Omni { .. } => {
            let ModelSpec::Omni {
                l1: Some(l1_m),
                l2: Some(l2_m),
                m2: Some(m2_g),
                m3: Some(m3_g),
                com2,
                com3,
                inertia1: Some(inertia1_gm2),
                inertia2: Some(inertia2_gm2),
                inertia3: Some(inertia3_gm2),
                gravity: Some(gravity_mps2),
            } = spec.with_defaults()
            else {
                unreachable!("with_defaults fills every field of the Omni")
            };
            BuiltModel::Omni(
                Omni::new(OmniParams {
                    l1_m,
                    l2_m,
                    m2_g,
                    m3_g,
                    com2_m: com2,
                    com3_m: com3,
                    inertia1_gm2,
                    inertia2_gm2,
                    inertia3_gm2,
                    gravity_mps2,
                })
                .map_err(map)?,
            )
        }
    };
    // Data that is finite can still overflow the model's parameters (a 1e154 m link: l² m
    // is infinite): refuse it here, naming the model, rather than fault inside the engine.
    let robot: &dyn Robot = match &built {
        BuiltModel::Planar(arm) => arm,
        BuiltModel::Omni(omni) => omni,
    };
    let mut theta = vec![0.0; robot.n_params()];
    robot.params(&mut theta);
    if let Some(k) = theta.iter().position(|x| !x.is_finite()) {
        return Err(SimError::invalid(
            path,
            format!("parameter {k} = {}", theta[k]),
            "the model's dynamic parameters overflow: its lengths, masses or inertias are too large",
        ));
    }
    Ok(built)
}

/// [`build_concrete_model`] behind the `Robot` trait.
pub fn build_model(i: usize, spec: &ModelSpec) -> Result<Arc<dyn Robot>, SimError> {
    build_model_at(&format!("robots.{i}.model"), spec)
}

/// An arm's model: a [`PlanarArm`] by its type (the engine evaluates planar arms of one to
/// four joints through `PlanarArm`'s kernels compiled for that joint count), or any [`Robot`].
/// Both give the same numbers: `Planar(arm)` and `Other(Arc::new(arm))` run bit for bit alike,
/// the first with less work. Dereferences to the [`Robot`].
#[derive(Debug, Clone)]
pub enum ArmModel {
    /// A planar arm.
    Planar(Arc<PlanarArm>),
    /// Any model, through the [`Robot`] trait.
    Other(Arc<dyn Robot>),
}

impl ArmModel {
    /// The model as a shared [`Robot`].
    pub fn to_robot(&self) -> Arc<dyn Robot> {
        match self {
            Self::Planar(arm) => arm.clone(),
            Self::Other(robot) => robot.clone(),
        }
    }
}

impl Deref for ArmModel {
    type Target = dyn Robot;
    fn deref(&self) -> &Self::Target {
        match self {
            Self::Planar(arm) => &**arm,
            Self::Other(robot) => &**robot,
        }
    }
}

impl From<PlanarArm> for ArmModel {
    fn from(arm: PlanarArm) -> Self {
        Self::Planar(Arc::new(arm))
    }
}

impl From<Arc<dyn Robot>> for ArmModel {
    fn from(robot: Arc<dyn Robot>) -> Self {
        Self::Other(robot)
    }
}

/// [`build_concrete_model_at`] as an [`ArmModel`]: a planar arm by its type, the Omni behind
/// the `Robot` trait.
pub fn build_arm_model_at(path: &str, spec: &ModelSpec) -> Result<ArmModel, SimError> {
    Ok(match build_concrete_model_at(path, spec)? {
        BuiltModel::Planar(arm) => ArmModel::from(arm),
        BuiltModel::Omni(omni) => ArmModel::Other(Arc::new(omni)),
    })
}

/// The model whose task is the end-effector pose `(x, y, φ)` (issue 17 part 3,
/// [`PlanarPose`]): a planar arm's, behind the `Robot` trait (`m = 3`). Another model is
/// refused at `path` (the field that asked for the pose, e.g. `robots.0.controller.task`).
/// The pose has three coordinates: an arm of fewer than three joints is refused too.
pub fn pose_model(path: &str, model: ArmModel) -> Result<ArmModel, SimError> {
    match model {
        ArmModel::Planar(arm) if arm.dof() < 3 => Err(SimError::invalid(
            path,
            "pose",
            format!(
                "the pose (x, y, φ) has 3 coordinates: it needs an arm of at least 3 joints \
                 (this one has {})",
                arm.dof()
            ),
        )),
        ArmModel::Planar(arm) => Ok(ArmModel::Other(Arc::new(PlanarPose::new(
            Arc::unwrap_or_clone(arm),
        )))),
        ArmModel::Other(robot) => Err(SimError::invalid(
            path,
            "pose",
            format!(
                "the pose (x, y, φ) is for planar arms; this model ({}) has the task of its tip \
                 position",
                robot.name()
            ),
        )),
    }
}

/// [`build_concrete_model_at`] behind the `Robot` trait.
pub fn build_model_at(path: &str, spec: &ModelSpec) -> Result<Arc<dyn Robot>, SimError> {
    Ok(match build_concrete_model_at(path, spec)? {
        BuiltModel::Planar(arm) => Arc::new(arm),
        BuiltModel::Omni(omni) => Arc::new(omni),
    })
}

/// The energy unit of a model's storage functions: mJ (g·m²/s²) for the Omni, J for planar
/// arms.
pub fn energy_unit(robot: &dyn Robot) -> &'static str {
    if robot.name() == "Omni" { "mJ" } else { "J" }
}

/// The torque unit of a model: the Omni's data are in g, m, s (torques in mN·m, Appendix B),
/// planar arms in SI (N·m).
pub fn torque_unit(robot: &dyn Robot) -> &'static str {
    if robot.name() == "Omni" {
        "mN·m"
    } else {
        "N·m"
    }
}
