//! Numerical inverse kinematics (damped least squares on the pose error),
//! used at reset to put the tool point at the start of the path.

use nalgebra::{Isometry3, Matrix6, Vector6};

use super::description::NUM_JOINTS;
use super::kinematics::Kinematics;

/// Settings of the iterative solver.
#[derive(Debug, Clone, Copy)]
pub struct IkSettings {
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Stop when the position error is below this (m) ...
    pub position_tolerance_m: f64,
    /// ... and the orientation error below this (rad).
    pub orientation_tolerance_rad: f64,
    /// Damping of the least-squares step.
    pub damping: f64,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self { max_iterations: 200, position_tolerance_m: 1e-8, orientation_tolerance_rad: 1e-8, damping: 1e-3 }
    }
}

/// Inverse kinematics found no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "inverse kinematics did not converge after {iterations} iterations: {position_error_m:.2e} m and \
     {orientation_error_rad:.2e} rad from the target; the target may be out of reach or the seed too far from it"
)]
pub struct IkError {
    /// Iterations run.
    pub iterations: usize,
    /// Remaining position error (m).
    pub position_error_m: f64,
    /// Remaining orientation error (rad).
    pub orientation_error_rad: f64,
}

/// Joint angles that put the tool point frame at `target` (base frame),
/// starting from `seed_rad`.
pub fn solve_ik(
    kinematics: &Kinematics,
    target: &Isometry3<f64>,
    seed_rad: &[f64; NUM_JOINTS],
    settings: &IkSettings,
) -> Result<[f64; NUM_JOINTS], IkError> {
    let mut q = *seed_rad;
    let converged = |e: &Vector6<f64>| {
        e.fixed_rows::<3>(0).norm() < settings.position_tolerance_m
            && e.fixed_rows::<3>(3).norm() < settings.orientation_tolerance_rad
    };
    for _ in 0..settings.max_iterations {
        let pose = kinematics.forward(&q);
        let e = pose_error(&pose.tool_point, target);
        if converged(&e) {
            return Ok(q);
        }
        let j = kinematics.jacobian(&pose);
        let jjt = j * j.transpose() + Matrix6::identity() * settings.damping.powi(2);
        let Some(x) = jjt.lu().solve(&e) else { break };
        let dq = j.transpose() * x;
        for (qi, d) in q.iter_mut().zip(dq.iter()) {
            *qi += d;
        }
    }
    let e = pose_error(&kinematics.forward(&q).tool_point, target);
    if converged(&e) {
        return Ok(q);
    }
    Err(IkError {
        iterations: settings.max_iterations,
        position_error_m: e.fixed_rows::<3>(0).norm(),
        orientation_error_rad: e.fixed_rows::<3>(3).norm(),
    })
}

/// The twist (position error; rotation vector) that takes `current` to `target`.
pub(crate) fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
