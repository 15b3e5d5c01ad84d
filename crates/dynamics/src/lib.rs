//! Exact Euler–Lagrange robot models for netrobots.
//!
//! Every model implements [`Robot`]: inertia `M(q)`, Coriolis matrix `C(q, q̇)` in the
//! Christoffel form (so `Ṁ − 2C` is skew-symmetric, Property A.1 of the dissertation), gravity
//! `g(q)`, energies, kinematics of any point on any link with its Jacobian, `J̇` and `∂J/∂q`, the
//! regressor `Y(q, q̇, v, a)` with the true parameter vector Θ (Property A.2), and the
//! manipulability `sqrt(det(J Jᵀ))` with its exact gradient.
//!
//! Models:
//! - [`PlanarArm`]: any number of revolute links in a vertical (or horizontal) plane, SI units.
//! - [`Omni`]: the three actuated joints of the PHANToM Omni (Appendix B), re-derived; see its
//!   docs for where it departs from the print and for its unit system.
//! - [`PlanarPose`]: a planar arm whose task is its end-effector's pose `(x, y, φ)`.
//!
//! Evaluation never allocates: outputs are written into caller-provided slices and `nalgebra`
//! views, and the provided methods that need temporaries take a [`Workspace`].

// Index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod linalg;
pub mod omni;
pub mod planar;
pub mod pose;
pub mod robot;
pub mod trig;

pub use error::ModelError;
pub use linalg::{MAX_DOF, MAX_TASK};
pub use omni::{Omni, OmniParams};
pub use planar::{PlanarArm, PlanarArmParams, ThetaConvention};
pub use pose::PlanarPose;
pub use robot::{MatMut, Robot, Workspace};
