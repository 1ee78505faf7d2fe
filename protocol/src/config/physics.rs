//! `[physics]`: the control period and the physics steps inside it.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{in_range, int_in_range, Validate};

/// The largest physics time step allowed (s).
pub const MAX_PHYSICS_DT_S: f64 = 1.0 / 240.0;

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
