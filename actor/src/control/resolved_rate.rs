//! Resolved-rate control: the action moves a reference along the path, and
//! damped least squares on the arm's Jacobian gives the joint speeds that
//! follow it, with feedback onto the path and onto the held orientation.

use nalgebra::{Isometry3, Matrix6, Point3, UnitQuaternion, Vector3, Vector6};

use grasp_protocol::config::{ControlConfig, PathConfig};

use crate::robot::{Kinematics, RobotDescription, NUM_JOINTS};

/// The policy's action, as applied (after clipping).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Action {
    /// The tool point's speed along world y (m/s).
    pub v_y_m_s: f64,
    /// The end effector's angular speed about world x, the path plane's normal (rad/s).
    pub omega_rad_s: f64,
}

/// The resolved-rate controller of one episode.
#[derive(Debug, Clone)]
pub struct ResolvedRateController {
    kinematics: Kinematics,
    control: ControlConfig,
    path: PathConfig,
    base_pose: Isometry3<f64>,
    max_joint_speed_rad_s: [f64; NUM_JOINTS],
    /// The end effector's orientation at the start (world).
    start_orientation: UnitQuaternion<f64>,
    /// Where along the path the action has moved the reference (m).
    reference_y_m: f64,
    /// How far the action has turned the reference about x (rad).
    reference_angle_rad: f64,
}

impl ResolvedRateController {
    /// A controller for `robot` standing at `base_pose` (world).
    pub fn new(
        robot: &RobotDescription,
        control: &ControlConfig,
        path: &PathConfig,
        base_pose: Isometry3<f64>,
    ) -> Self {
        Self {
            kinematics: Kinematics::new(robot),
            control: control.clone(),
            path: path.clone(),
            base_pose,
            max_joint_speed_rad_s: std::array::from_fn(|i| robot.joints[i].max_velocity_rad_s),
            start_orientation: UnitQuaternion::identity(),
            reference_y_m: 0.0,
            reference_angle_rad: 0.0,
        }
    }

    /// Starts an episode with the arm at `q_rad`: the reference is where the tool point is.
    pub fn reset(&mut self, q_rad: &[f64; NUM_JOINTS]) {
        let tool = self.base_pose * self.kinematics.forward(q_rad).tool_point;
        self.start_orientation = tool.rotation;
        self.reference_y_m = tool.translation.y;
        self.reference_angle_rad = 0.0;
    }

    /// The end effector's orientation at the start of the episode (world).
    pub fn start_orientation(&self) -> UnitQuaternion<f64> {
        self.start_orientation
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
        // reference orientation (the start turned about x by the reference angle).
        let reference_point = Point3::new(self.path.plane_x_m, self.reference_y_m, self.path.z_at(self.reference_y_m));
        let reference_orientation =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.reference_angle_rad) * self.start_orientation;
        let position_error = reference_point.coords - p;
        let orientation_error = (reference_orientation * tool.rotation.inverse()).scaled_axis();

        // Move the reference by the action, within the path's range and never
        // more than max_reference_lead_m ahead of the tool point.
        let lead = self.control.max_reference_lead_m;
        let y_next = (self.reference_y_m + action.v_y_m_s * period_s)
            .clamp(self.path.y_min_m, self.path.y_max_m)
            .clamp(p.y - lead, p.y + lead);
        let v_y = (y_next - self.reference_y_m) / period_s;
        let angle_next = (self.reference_angle_rad + action.omega_rad_s * period_s)
            .clamp(self.control.ee_angle_min_rad, self.control.ee_angle_max_rad);
        let omega = (angle_next - self.reference_angle_rad) / period_s;
        self.reference_y_m = y_next;
        self.reference_angle_rad = angle_next;

        // Feed-forward along the path: z follows from y.
        let v_ff = Vector3::new(0.0, v_y, self.path.slope_at(self.reference_y_m) * v_y);
        let w_ff = Vector3::new(omega, 0.0, 0.0);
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
