//! `[physics]`: the control period, the physics steps inside it, and how the
//! arm is driven.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, int_in_range, Validate};

/// The largest physics time step allowed (s).
pub const MAX_PHYSICS_DT_S: f64 = 1.0 / 240.0;

/// How the arm's joints follow the controller's joint speeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmModel {
    /// Each joint a torque-bounded servo (bounded by the URDF's effort
    /// limits) inside rapier's reduced-coordinate multibody: the cuboid's
    /// contacts can push the arm off its reference.
    TorqueServo,
    /// The arm follows the (acceleration-bounded) joint speeds exactly, as
    /// the robot's own joint controller makes it on `speedj`: every link a
    /// kinematic body placed by forward kinematics, so the contact cannot
    /// push it back. The joint torques the motion would need are computed
    /// by inverse dynamics, contact forces included, and steps past the
    /// effort limits are counted (the robot would stop there).
    Velocity,
}

impl ArmModel {
    /// Every model, in the order the docs list them.
    pub const ALL: [ArmModel; 2] = [ArmModel::TorqueServo, ArmModel::Velocity];

    /// The name in the TOML (`"torque_servo"`, `"velocity"`).
    pub fn name(self) -> &'static str {
        match self {
            ArmModel::TorqueServo => "torque_servo",
            ArmModel::Velocity => "velocity",
        }
    }

    /// The model a TOML name (or a command line's `--arm`) names; the error
    /// lists the names there are.
    pub fn from_name(name: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|m| m.name()).collect();
            format!("unknown arm model `{name}`: use one of {}", names.join(", "))
        })
    }
}

/// Time stepping of the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time between two actions of the policy (s).
    pub control_period_s: f64,
    /// Physics steps per control period; the physics step is
    /// `control_period_s / substeps_per_control_step` and must be at most 1/240 s.
    pub substeps_per_control_step: u32,
    /// Constraint-solver iterations of one physics step (rapier's `num_solver_iterations`).
    pub solver_iterations: u32,
    /// Projected Gauss–Seidel sweeps over the velocity constraints (contacts,
    /// joints, motors) inside each solver iteration (rapier's
    /// `num_internal_pgs_iterations`, default 1). Cheaper than a solver
    /// iteration, which also integrates the arm's dynamics again; enough of
    /// them keep a policy from learning what only an unconverged solver allows.
    pub internal_pgs_iterations: u32,
    /// Shapes closer than this get (speculative) contact constraints (m):
    /// large enough for the fastest approach within one physics step, small
    /// enough that the collar's walls, a few millimetres from the cuboid, do
    /// not all become constraints at once (rapier's `prediction_distance`).
    pub contact_prediction_distance_m: f64,
    /// Natural frequency of rapier's soft contact constraint (Hz), between
    /// moving bodies and against the desk alike: the higher, the stiffer the
    /// contact and the shallower shapes sink into each other under load. Keep
    /// it well above the joint servos' (√`control.servo_stiffness_per_s2` / 2π),
    /// or the arm presses the cuboid into the collar or the desk (rapier's
    /// default, 30 Hz, let the cuboid sink 1.9 mm into a collar wall).
    pub contact_natural_frequency_hz: f64,
    /// Damping ratio of the soft contact constraint (1 = critical; rapier's default is 10).
    pub contact_damping_ratio: f64,
    /// How the arm's joints follow the commanded speeds: `"torque_servo"`
    /// (servos in a multibody) or `"velocity"` (followed exactly, kinematic
    /// links); see [`ArmModel`].
    pub arm: ArmModel,
}

impl PhysicsConfig {
    /// The physics time step (s).
    pub fn dt_s(&self) -> f64 {
        self.control_period_s / f64::from(self.substeps_per_control_step)
    }
}

impl Validate for PhysicsConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        in_range(p, "control_period_s", self.control_period_s, 1e-3, 1.0)?;
        int_in_range(p, "substeps_per_control_step", self.substeps_per_control_step.into(), 1, 1000)?;
        int_in_range(p, "solver_iterations", self.solver_iterations.into(), 1, 64)?;
        int_in_range(p, "internal_pgs_iterations", self.internal_pgs_iterations.into(), 1, 64)?;
        in_range(p, "contact_prediction_distance_m", self.contact_prediction_distance_m, 1e-4, 0.1)?;
        in_range(p, "contact_natural_frequency_hz", self.contact_natural_frequency_hz, 1.0, 1e4)?;
        in_range(p, "contact_damping_ratio", self.contact_damping_ratio, 0.0, 100.0)?;
        if self.dt_s() > MAX_PHYSICS_DT_S * (1.0 + 1e-9) {
            return Err(InvalidValue::new(
                format!("{p}.substeps_per_control_step"),
                self.substeps_per_control_step,
                format!(
                    "gives a physics step of {:.6} s; it must be at most 1/240 s: use at least {} substeps for a {} s control period",
                    self.dt_s(),
                    (self.control_period_s / MAX_PHYSICS_DT_S).ceil(),
                    self.control_period_s
                ),
            ));
        }
        Ok(())
    }
}
