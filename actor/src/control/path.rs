//! Geometry of the planned path.

use nalgebra::{Point3, UnitQuaternion};

use grasp_protocol::config::PathConfig;

/// Distance from `p` (world, m) to the path curve: the out-of-plane offset
/// combined with the in-plane distance to the parabola (m).
pub fn distance_to_path_m(path: &PathConfig, p: &Point3<f64>) -> f64 {
    // Closest point on the parabola in the (y, z) plane: minimise
    // (y' − y)² + (f(y') − z)² by Newton's method from y' = y.
    let (y, z) = (p.y, p.z);
    let mut t = y;
    for _ in 0..20 {
        let f = path.z_at(t) - z;
        let df = path.slope_at(t);
        let g = (t - y) + f * df; // half the derivative
        let h = 1.0 + df * df + f * 2.0 * path.a_per_m;
        if h.abs() < 1e-12 {
            break;
        }
        let step = g / h;
        t -= step;
        if step.abs() < 1e-13 {
            break;
        }
    }
    let in_plane = ((t - y).powi(2) + (path.z_at(t) - z).powi(2)).sqrt();
    let out_of_plane = p.x - path.plane_x_m;
    (in_plane * in_plane + out_of_plane * out_of_plane).sqrt()
}

/// The end effector's angle about world x relative to `start` (rad, in (−π, π]):
/// how far the frame's y axis has turned in the world's (y, z) plane.
pub fn ee_angle_about_x_rad(current: &UnitQuaternion<f64>, start: &UnitQuaternion<f64>) -> f64 {
    let relative = (current * start.inverse()).to_rotation_matrix();
    let m = relative.matrix();
    m[(2, 1)].atan2(m[(1, 1)])
}
