//! Resolved-rate control: the action moves a reference along the path, and
//! damped least squares on the arm's Jacobian gives the joint speeds that
//! follow it, with feedback onto the path and onto the held orientation.

use nalgebra::{Isometry3, Matrix6, Point3, Unit, UnitQuaternion, Vector3, Vector6};

use grasp_protocol::config::ControlConfig;

use super::path::PlannedPath;
use crate::robot::{Kinematics, RobotDescription, NUM_JOINTS};

/// The policy's action, as applied (after clipping), in the path's frame
/// (see [`PlannedPath`]); in the fixed scene, along world y and about world x.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Action {
    /// The tool point's speed along the path's axis, toward the path's end (m/s).
    pub v_y_m_s: f64,
    /// The end effector's angular speed about the path's turn axis (its
    /// plane's normal, oriented with its direction) (rad/s).
    pub omega_rad_s: f64,
}

/// The resolved-rate controller of one episode.
#[derive(Debug, Clone)]
pub struct ResolvedRateController {
    kinematics: Kinematics,
    control: ControlConfig,
    path: PlannedPath,
    base_pose: Isometry3<f64>,
    max_joint_speed_rad_s: [f64; NUM_JOINTS],
    /// The end effector's orientation at the start (world).
    start_orientation: UnitQuaternion<f64>,
    /// Where along the path's axis the action has moved the reference (s, m).
    reference_s_m: f64,
    /// How far the action has turned the reference about the path's turn axis (rad).
    reference_angle_rad: f64,
}

impl ResolvedRateController {
    /// A controller for `robot` standing at `base_pose` (world).
    pub fn new(
        robot: &RobotDescription,
        control: &ControlConfig,
        path: PlannedPath,
        base_pose: Isometry3<f64>,
    ) -> Self {
        Self {
            kinematics: Kinematics::new(robot),
            control: control.clone(),
            path,
            base_pose,
            max_joint_speed_rad_s: std::array::from_fn(|i| robot.joints[i].max_velocity_rad_s),
            start_orientation: UnitQuaternion::identity(),
            reference_s_m: 0.0,
            reference_angle_rad: 0.0,
        }
    }

    /// Starts an episode along `path` with the arm at `q_rad`: the
    /// reference is where the tool point is.
    pub fn reset(&mut self, q_rad: &[f64; NUM_JOINTS], path: PlannedPath) {
        let tool = self.base_pose * self.kinematics.forward(q_rad).tool_point;
        self.path = path;
        self.start_orientation = tool.rotation;
        self.reference_s_m = self.path.s_of(&Point3::from(tool.translation.vector));
        self.reference_angle_rad = 0.0;
    }

    /// The end effector's orientation at the start of the episode (world).
    pub fn start_orientation(&self) -> UnitQuaternion<f64> {
        self.start_orientation
    }

    /// Every joint's speed limit (rad/s, the robot description's), to which
    /// commands are scaled.
    pub fn max_joint_speed_rad_s(&self) -> [f64; NUM_JOINTS] {
        self.max_joint_speed_rad_s
    }

    /// The episode's path.
    pub fn path(&self) -> &PlannedPath {
        &self.path
    }

    /// Clips a raw policy output to the configured action limits; NaN stays NaN.
    pub fn clip(&self, raw: [f64; 2]) -> Action {
        Action {
            v_y_m_s: raw[0].clamp(-self.control.max_tool_speed_y_m_s, self.control.max_tool_speed_y_m_s),
            omega_rad_s: raw[1].clamp(-self.control.max_angular_speed_rad_s, self.control.max_angular_speed_rad_s),
        }
    }

    /// The joint speeds (rad/s) to hold for the next `period_s`, from the
    /// arm's joint angles `q_rad` and the clipped `action`.
    pub fn command(&mut self, q_rad: &[f64; NUM_JOINTS], action: Action, period_s: f64) -> [f64; NUM_JOINTS] {
        let arm = self.kinematics.forward(q_rad);
        let tool = self.base_pose * arm.tool_point;
        let p = tool.translation.vector;

        // Feedback: back onto the reference point on the path, and to the
        // reference orientation (the start turned about the path's turn axis
        // by the reference angle).
        let path = &self.path;
        let reference_point = path.point_at(self.reference_s_m);
        let turn_axis = Unit::new_unchecked(path.turn_axis());
        let reference_orientation =
            UnitQuaternion::from_axis_angle(&turn_axis, self.reference_angle_rad) * self.start_orientation;
        let position_error = reference_point.coords - p;
        let orientation_error = (reference_orientation * tool.rotation.inverse()).scaled_axis();

        // Move the reference by the action, toward the path's end, within the
        // path's range and never more than max_reference_lead_m ahead of the
        // tool point.
        let lead = self.control.max_reference_lead_m;
        let (s_min, s_max) = path.s_range_m();
        let s_tool = path.s_of(&Point3::from(p));
        let s_next = (self.reference_s_m + path.direction() * action.v_y_m_s * period_s)
            .clamp(s_min, s_max)
            .clamp(s_tool - lead, s_tool + lead);
        let v_s = (s_next - self.reference_s_m) / period_s;
        let angle_next = (self.reference_angle_rad + action.omega_rad_s * period_s)
            .clamp(self.control.ee_angle_min_rad, self.control.ee_angle_max_rad);
        let omega = (angle_next - self.reference_angle_rad) / period_s;
        self.reference_s_m = s_next;
        self.reference_angle_rad = angle_next;

        // Feed-forward along the path: z follows from s.
        let u = path.axis();
        let v_ff = Vector3::new(u.x * v_s, u.y * v_s, path.slope_at(self.reference_s_m) * v_s);
        let w_ff = turn_axis.into_inner() * omega;
        let v = v_ff + position_error * self.control.position_gain_per_s;
        let w = w_ff + orientation_error * self.control.orientation_gain_per_s;

        // The twist in the base frame, where the Jacobian lives.
        let to_base = self.base_pose.rotation.inverse();
        let (v, w) = (to_base * v, to_base * w);
        let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let qd = self.damped_least_squares(&self.kinematics.jacobian(&arm), &twist);

        // Respect every joint's speed limit, keeping the direction of motion.
        let scale = qd.iter().zip(&self.max_joint_speed_rad_s).map(|(q, m)| q.abs() / m).fold(1.0, f64::max);
        std::array::from_fn(|i| qd[i] / scale)
    }

    /// q̇ = Jᵀ (J Jᵀ + λ² I)⁻¹ x, with λ growing from 0 to `dls_max_damping`
    /// as the smallest singular value of J falls below `dls_singular_threshold`.
    fn damped_least_squares(&self, j: &Matrix6<f64>, twist: &Vector6<f64>) -> Vector6<f64> {
        let jjt = j * j.transpose();
        let sigma_min = jjt.symmetric_eigenvalues().min().max(0.0).sqrt();
        let eps = self.control.dls_singular_threshold;
        let lambda2 = if sigma_min < eps {
            (1.0 - (sigma_min / eps).powi(2)) * self.control.dls_max_damping.powi(2)
        } else {
            0.0
        };
        let a = jjt + Matrix6::identity() * lambda2;
        match a.cholesky() {
            Some(c) => j.transpose() * c.solve(twist),
            None => Vector6::zeros(),
        }
    }
}
