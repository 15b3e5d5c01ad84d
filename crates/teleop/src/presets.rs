//! The Section 4.5 data (SCENARIOS.md, Chapter 4) as ready scenarios, and the base-placement
//! resolution.
//!
//! Common data: master m = [3.14, 2.26] kg, I = [0.16, 0.07] kg m², L = [1.04, 0.96] m; slave
//! m = [3.12, 1.85, 1.02], I = [0.12, 0.07, 0.04], L = [1.08, 0.98, 0.94]; g = 9.8 (centres of
//! mass at mid-link); λ = 0.8, k_r = 8, K_1 = 2 I_2, K_2 = 2 I_3, K_J = 5 I_2; T1 = 0.3 s,
//! T2 = 0.4 s; q_1(0) = [1.2, 0.8].
//!
//! # Base placement (the gap of SCENARIOS.md)
//! The text gives no bases. With both at the origin the slave's initial tip (2.96 m away) and
//! the set-point [−0.3, 2] (2.02 m) lie outside the master's 2.0 m reach, so the master is
//! driven into its stretched-out singularity within seconds ([`LITERAL_MASTER_BASE_M`]; the run
//! stops with `TeleopDivergence::Singular { arm: Master }`, tested).
//!
//! Resolution: one world frame, the slave's: the slave base at the origin (so the wall `x = 0`
//! and the obstacle `X_o = [0.1, 0.9]` are where the text puts them relative to the slave), and
//! the master base at [`MASTER_BASE_M`] = [0.9, 0.6] m, with every master set-point of
//! Section 4.5 taken in that world frame. From there the master reaches every set-point
//! ([−0.3, 2] at 1.84 m, [−0.6, 1.5] at 1.75 m, [−0.5, 1.5] at 1.66 m, [0.5, 1] at 0.57 m) and
//! the slave's initial tip [2.73, 1.16] (1.92 m; the arms meet well inside), with both links
//! away from the aligned (2.0 m) and folded (0.08 m) singularities. Teleoperated arms stand at
//! different sites, so a base offset is only the map between the two workspaces.
//!
//! The initial slave angles of `ch4.teleop_wall` are not given: [`WALL_SLAVE_Q0`] is used.

use nalgebra::DMatrix;
use netrobots_dde::Delay;
use netrobots_dynamics::{PlanarArm, PlanarArmParams, Robot, ThetaConvention};

use crate::scenario::{ArmConfig, Environment, HumanModel, SetPoint, TeleopScenario, Wall};
use crate::subtask::{JointLimit, Obstacle, ProtectedPoint, SubTask, WeightedSubTask};

/// Master base of the resolution (module docs), world frame, m.
pub const MASTER_BASE_M: [f64; 2] = [0.9, 0.6];
/// Slave base, m.
pub const SLAVE_BASE_M: [f64; 2] = [0.0, 0.0];
/// The literal reading: the master base at the origin too.
pub const LITERAL_MASTER_BASE_M: [f64; 2] = [0.0, 0.0];
/// `q_1(0)`.
pub const MASTER_Q0: [f64; 2] = [1.2, 0.8];
/// `q_2(0)` of the damping and joint-limit runs.
pub const DAMPING_SLAVE_Q0: [f64; 3] = [0.5, -0.3, 0.3];
/// `q_2(0)` of the obstacle runs.
pub const OBSTACLE_SLAVE_Q0: [f64; 3] = [0.5, -0.3, 0.4];
/// `q_2(0)` chosen for the wall run (not given in the text).
pub const WALL_SLAVE_Q0: [f64; 3] = [0.5, -0.3, 0.3];
/// Printed master estimate Θ_1(0) (ERRATA 7: the canonical ordering, no g).
pub const MASTER_THETA0: [f64; 5] = [4.0, 1.0, 0.5, 4.0, 1.0];
/// Printed slave estimate Θ_2(0) (gravity entries multiplied by g, ERRATA 7).
pub const SLAVE_THETA0_PRINTED: [f64; 9] = [7.0, 3.0, 1.0, 3.0, 1.0, 1.0, 60.0, 30.0, 10.0];

/// The 2-link master of Section 4.5.
#[allow(clippy::approx_constant)] // 3.14 kg is data, not π
pub fn master_arm() -> PlanarArm {
    PlanarArm::new(PlanarArmParams {
        lengths_m: vec![1.04, 0.96],
        masses_kg: vec![3.14, 2.26],
        inertias_kgm2: vec![0.16, 0.07],
        ..Default::default()
    })
    .expect("Section 4.5 master data are valid")
}

/// The 3-link slave of Section 4.5.
pub fn slave_arm() -> PlanarArm {
    PlanarArm::new(PlanarArmParams {
        lengths_m: vec![1.08, 0.98, 0.94],
        masses_kg: vec![3.12, 1.85, 1.02],
        inertias_kgm2: vec![0.12, 0.07, 0.04],
        ..Default::default()
    })
    .expect("Section 4.5 slave data are valid")
}

/// Dynamic uncertainty of a preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Uncertainty {
    /// The printed Θ(0) and Γ_1 = 0.75 I_5, Γ_2 = 0.75 I_9 (adaptive).
    Printed,
    /// Exact parameters, no adaptation (Theorem 4.3's setting).
    Known,
}

fn arm_cfg(
    arm: PlanarArm,
    base: [f64; 2],
    q0: &[f64],
    k: f64,
    unc: Uncertainty,
    theta0: Vec<f64>,
    subtasks: Vec<WeightedSubTask>,
) -> ArmConfig {
    let (n, p) = (arm.dof(), arm.n_params());
    let (theta_hat0, gamma) = match unc {
        Uncertainty::Printed => (theta0, Some(DMatrix::identity(p, p) * 0.75)),
        Uncertainty::Known => {
            let mut th = vec![0.0; p];
            arm.params(&mut th);
            (th, None)
        }
    };
    ArmConfig {
        robot: std::sync::Arc::new(arm),
        base_m: base.to_vec(),
        q0_rad: q0.to_vec(),
        qd0_radps: vec![0.0; n],
        k_s: DMatrix::identity(n, n) * k,
        theta_hat0,
        gamma,
        subtasks,
    }
}

/// A Section 4.5 scenario with the common data, the resolved bases, `dt = 2e-3 s`,
/// `record_every = 10`.
pub fn section_4_5(
    slave_q0: [f64; 3],
    human: HumanModel,
    environment: Environment,
    slave_subtasks: Vec<WeightedSubTask>,
    uncertainty: Uncertainty,
    t_final_secs: f64,
) -> TeleopScenario {
    let m = master_arm();
    let s = slave_arm();
    let s_theta0 = s.theta_from_convention(&SLAVE_THETA0_PRINTED, ThetaConvention::GravityTimesG);
    TeleopScenario {
        master: arm_cfg(
            m,
            MASTER_BASE_M,
            &MASTER_Q0,
            2.0,
            uncertainty,
            MASTER_THETA0.to_vec(),
            Vec::new(),
        ),
        slave: arm_cfg(
            s,
            SLAVE_BASE_M,
            &slave_q0,
            2.0,
            uncertainty,
            s_theta0,
            slave_subtasks,
        ),
        lambda: 0.8,
        k_r: 8.0,
        k_j: DMatrix::identity(2, 2) * 5.0,
        delay_master_to_slave: Delay::constant(0.3).expect("valid"),
        delay_slave_to_master: Delay::constant(0.4).expect("valid"),
        human,
        environment,
        dt_secs: 2e-3,
        t_final_secs,
        record_every: 10,
        min_manipulability: 1e-2,
        warn_manipulability: 0.2,
        max_abs_state: 1e6,
    }
}

/// `ch4.teleop_damping`: F1 = −12 Ẋ1, no sub-task.
pub fn ch4_teleop_damping(uncertainty: Uncertainty, t_final_secs: f64) -> TeleopScenario {
    section_4_5(
        DAMPING_SLAVE_Q0,
        HumanModel::Damping { k_d: 12.0 },
        Environment::FreeSpace,
        Vec::new(),
        uncertainty,
        t_final_secs,
    )
}

/// The joint limits of `ch4.teleop_joint_limits`: q_21 ∈ [−0.5, 0.5], q_22 ∈ [−1, 0.5].
pub fn joint_limits_subtask() -> WeightedSubTask {
    WeightedSubTask::unit(SubTask::JointLimits(vec![
        JointLimit {
            joint: 0,
            min_rad: -0.5,
            max_rad: 0.5,
        },
        JointLimit {
            joint: 1,
            min_rad: -1.0,
            max_rad: 0.5,
        },
    ]))
}

/// `ch4.teleop_joint_limits`.
pub fn ch4_teleop_joint_limits(uncertainty: Uncertainty, t_final_secs: f64) -> TeleopScenario {
    section_4_5(
        DAMPING_SLAVE_Q0,
        HumanModel::Damping { k_d: 12.0 },
        Environment::FreeSpace,
        vec![joint_limits_subtask()],
        uncertainty,
        t_final_secs,
    )
}

/// The obstacle of `ch4.teleop_obstacle`: X_o = [0.1, 0.9], R = 0.7, r = 0.35.
pub fn obstacle() -> Obstacle {
    Obstacle {
        center_m: vec![0.1, 0.9],
        avoid_radius_m: 0.7,
        safe_radius_m: 0.35,
    }
}

/// "The first two joints" read as the two moving joints nearest the base: the far ends of links
/// 1 and 2 (the base joint cannot move).
pub fn obstacle_points() -> Vec<ProtectedPoint> {
    let s = slave_arm();
    vec![
        ProtectedPoint {
            link: 0,
            at_m: s.link_length(0),
        },
        ProtectedPoint {
            link: 1,
            at_m: s.link_length(1),
        },
    ]
}

/// `ch4.teleop_obstacle` (`avoid = true`) and `ch4.teleop_obstacle_off`; t to 50 s in the text.
pub fn ch4_teleop_obstacle(
    avoid: bool,
    uncertainty: Uncertainty,
    t_final_secs: f64,
) -> TeleopScenario {
    let human = HumanModel::SpringDamper {
        stiffness_n_per_m: 80.0,
        damping_ns_per_m: 10.0,
        schedule: vec![
            SetPoint {
                start_secs: 13.0,
                end_secs: 23.0,
                target_m: vec![-0.3, 2.0],
            },
            SetPoint {
                start_secs: 30.0,
                end_secs: 45.0,
                target_m: vec![-0.6, 1.5],
            },
        ],
    };
    let sub = if avoid {
        vec![WeightedSubTask::unit(SubTask::CollisionAvoidance {
            points: obstacle_points(),
            obstacles: vec![obstacle()],
        })]
    } else {
        Vec::new()
    };
    section_4_5(
        OBSTACLE_SLAVE_Q0,
        human,
        Environment::FreeSpace,
        sub,
        uncertainty,
        t_final_secs,
    )
}

/// The wall of `ch4.teleop_wall`: x = 0, 80 N/m, 0.1 N s/m, acting on x < 0.
pub fn wall() -> Wall {
    Wall {
        point_m: vec![0.0, 0.0],
        normal: vec![1.0, 0.0],
        stiffness_n_per_m: 80.0,
        damping_ns_per_m: 0.1,
    }
}

/// `ch4.teleop_wall` with (`singularity_avoidance = true`) or without (4.39); no uncertainty.
pub fn ch4_teleop_wall(singularity_avoidance: bool, t_final_secs: f64) -> TeleopScenario {
    let human = HumanModel::SpringDamper {
        stiffness_n_per_m: 30.0,
        damping_ns_per_m: 15.0,
        schedule: vec![
            SetPoint {
                start_secs: 15.0,
                end_secs: 30.0,
                target_m: vec![-0.5, 1.5],
            },
            SetPoint {
                start_secs: 30.0,
                end_secs: f64::INFINITY,
                target_m: vec![0.5, 1.0],
            },
        ],
    };
    let sub = if singularity_avoidance {
        vec![WeightedSubTask::unit(SubTask::SingularityAvoidance)]
    } else {
        Vec::new()
    };
    section_4_5(
        WALL_SLAVE_Q0,
        human,
        Environment::Walls(vec![wall()]),
        sub,
        Uncertainty::Known,
        t_final_secs,
    )
}
