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
    /// Shapes closer than this get (speculative) contact constraints (m):
    /// large enough for the fastest approach within one physics step, small
    /// enough that the collar's walls, a few millimetres from the cuboid, do
    /// not all become constraints at once (rapier's `prediction_distance`).
    pub contact_prediction_distance_m: f64,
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
        in_range(p, "contact_prediction_distance_m", self.contact_prediction_distance_m, 1e-4, 0.1)?;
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
