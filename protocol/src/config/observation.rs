//! `[observation]`: what the policy sees.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::{positive, Validate};

/// The largest observation any preset has; fixed-size message layouts use it.
pub const MAX_OBSERVATION_DIM: usize = 32;

/// The action's size: (v_y, ω).
pub const ACTION_DIM: usize = 2;

/// What the learner's value network may see beyond the observation
/// (`ppo.value_network.privileged_inputs`) and the policy never does: the
/// episode's hidden physics and the task's hold timer, in this order. Every
/// batch carries them ([`PRIVILEGED_DIM`] per transition); no observation
/// preset contains them, so the actors' policy cannot depend on them.
pub const PRIVILEGED_FIELDS: [(&str, &str); PRIVILEGED_DIM] = [
    ("end_effector_friction", "the episode's collar (end-effector) friction coefficient"),
    ("desk_friction", "the episode's desk friction coefficient"),
    ("cuboid_mass_kg", "the episode's cuboid mass (kg)"),
    ("hold_progress", "time the cuboid has been held horizontal and still / `reward.stable_hold_s` (0 at a start)"),
];

/// Entries of [`PRIVILEGED_FIELDS`].
pub const PRIVILEGED_DIM: usize = 4;

/// Declares [`ObservationField`]: every entry an observation can hold, with
/// its name (as in traces and docs) and its meaning, in one table.
macro_rules! observation_fields {
    ($( $(#[$doc:meta])* $variant:ident => $name:literal, $meaning:literal; )*) => {
        /// One entry of an observation vector. The presets list their entries
        /// in order ([`ObservationPreset::fields`]); the environment fills each
        /// by its field, so the order lives here alone.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum ObservationField {
            $( $(#[$doc])* $variant, )*
        }

        impl ObservationField {
            /// Every field, in declaration order.
            pub const ALL: &'static [ObservationField] = &[$( Self::$variant, )*];

            /// The entry's name, as traces and docs print it.
            pub const fn name(self) -> &'static str {
                match self { $( Self::$variant => $name, )* }
            }

            /// What the entry holds and how it is scaled (one line, for docs).
            pub const fn meaning(self) -> &'static str {
                match self { $( Self::$variant => $meaning, )* }
            }
        }
    };
}

observation_fields! {
    /// The tool point's travel along the path since the episode's start.
    ToolY => "tool_y", "the tool point's travel along the path's axis toward its end since the start / `y_scale_m` (in the fixed scene: (y − y at the start) / `y_scale_m`)";
    /// The end effector's angle about the path plane's normal.
    EeAngle => "ee_angle", "the end effector's turn since the start about the path's turn axis (world x in the fixed scene) / `angle_scale_rad`";
    /// The cuboid's centre relative to the tool point, end-effector frame, x.
    CuboidOffsetX => "cuboid_offset_x", "cuboid centre − tool point, end-effector frame, x / `offset_scale_m`";
    /// The same, y.
    CuboidOffsetY => "cuboid_offset_y", "the same, y";
    /// The same, z.
    CuboidOffsetZ => "cuboid_offset_z", "the same, z";
    /// The cuboid's long axis (unit vector), end-effector frame, x.
    CuboidAxisX => "cuboid_axis_x", "the cuboid's long axis (unit vector), end-effector frame, x";
    /// The same, y.
    CuboidAxisY => "cuboid_axis_y", "the same, y";
    /// The same, z.
    CuboidAxisZ => "cuboid_axis_z", "the same, z";
    /// The cuboid's velocity relative to the end effector, x.
    CuboidRelVelocityX => "cuboid_rel_velocity_x", "velocity of the cuboid's centre relative to the end effector, end-effector frame, x / `velocity_scale_m_s`";
    /// The same, y.
    CuboidRelVelocityY => "cuboid_rel_velocity_y", "the same, y";
    /// The same, z.
    CuboidRelVelocityZ => "cuboid_rel_velocity_z", "the same, z";
    /// The cuboid's angular velocity relative to the end effector, x.
    CuboidRelAngularVelocityX => "cuboid_rel_angular_velocity_x", "angular velocity of the cuboid relative to the end effector, end-effector frame, x / `angular_velocity_scale_rad_s`";
    /// The same, y.
    CuboidRelAngularVelocityY => "cuboid_rel_angular_velocity_y", "the same, y";
    /// The same, z.
    CuboidRelAngularVelocityZ => "cuboid_rel_angular_velocity_z", "the same, z";
    /// 1 while the cuboid touches the end effector.
    TouchingEndEffector => "touching_end_effector", "1 while the cuboid touches the end effector, else 0";
    /// 1 while the cuboid touches the desk.
    TouchingDesk => "touching_desk", "1 while the cuboid touches the desk, else 0";
    /// The path's curvature.
    PathCurvature => "path_curvature", "the path's curvature a of z = a·s² + z_v (1/m)";
    /// Which way the path runs.
    PathDirection => "path_direction", "+1 or −1: which way along its plane's axis the path runs from its vertex";
    /// The path plane's yaw.
    PathYaw => "path_yaw", "the path plane's yaw about world z from the fixed scene's / `angle_scale_rad`";
    /// Where the path's vertex is, x.
    PathVertexOffsetX => "path_vertex_offset_x", "the path vertex's (the planned cuboid centre's) world x − the fixed scene's / `offset_scale_m`";
    /// The same, y.
    PathVertexOffsetY => "path_vertex_offset_y", "the same, y";
    /// The cuboid's nominal side.
    CuboidSide => "cuboid_side", "the cuboid's nominal side / `offset_scale_m`";
    /// The cuboid's nominal length.
    CuboidLength => "cuboid_length", "the cuboid's nominal length / `offset_scale_m`";
    /// The tool point's speed along the path's axis.
    ToolSpeed => "tool_speed", "the tool point's velocity along the path's axis toward its end / `velocity_scale_m_s` (the arm's own motion, from its joint speeds)";
    /// The end effector's angular speed about the path's turn axis.
    EeAngularSpeed => "ee_angular_speed", "the end effector's angular velocity about the path's turn axis / `angular_velocity_scale_rad_s` (the arm's own motion)";
    /// The hold timer's progress.
    HoldProgress => "hold_progress", "time the cuboid has been held horizontal and still / `reward.stable_hold_s`, at most 1 (0 at a start): the work cell's own success timer";
    /// `cuboid_rel_velocity_x` one control step earlier.
    PreviousCuboidRelVelocityX => "previous_cuboid_rel_velocity_x", "`cuboid_rel_velocity_x` one control step earlier, as it was observed then (its noise and mirroring with it; at a start, the current entry)";
    /// The same, y.
    PreviousCuboidRelVelocityY => "previous_cuboid_rel_velocity_y", "the same, `cuboid_rel_velocity_y`";
    /// The same, z.
    PreviousCuboidRelVelocityZ => "previous_cuboid_rel_velocity_z", "the same, `cuboid_rel_velocity_z`";
    /// `cuboid_rel_angular_velocity_x` one control step earlier.
    PreviousCuboidRelAngularVelocityX => "previous_cuboid_rel_angular_velocity_x", "the same, `cuboid_rel_angular_velocity_x`";
    /// The same, y.
    PreviousCuboidRelAngularVelocityY => "previous_cuboid_rel_angular_velocity_y", "the same, `cuboid_rel_angular_velocity_y`";
    /// The same, z.
    PreviousCuboidRelAngularVelocityZ => "previous_cuboid_rel_angular_velocity_z", "the same, `cuboid_rel_angular_velocity_z`";
    /// `ee_angular_speed` one control step earlier.
    PreviousEeAngularSpeed => "previous_ee_angular_speed", "the same, `ee_angular_speed`";
}

impl ObservationField {
    /// Whether the entry is measured on the robot (and so noisy under
    /// `observation.noise_std`): the tool's and the cuboid's poses and
    /// velocities. The path's parameters and the cuboid's nominal size are
    /// what the work cell planned (exact), the contact flags are 0 or 1.
    /// An entry of the previous step ([`ObservationField::previous_of`]) is
    /// not measured anew: it carries the noise it was observed with.
    pub const fn is_measured(self) -> bool {
        !matches!(
            self,
            Self::TouchingEndEffector
                | Self::TouchingDesk
                | Self::PathCurvature
                | Self::PathDirection
                | Self::PathYaw
                | Self::PathVertexOffsetX
                | Self::PathVertexOffsetY
                | Self::CuboidSide
                | Self::CuboidLength
                | Self::HoldProgress
        ) && self.previous_of().is_none()
    }

    /// The entry this one repeats from the previous control step (the
    /// entries of `robust_history`), or `None` for an entry of the present
    /// moment. A repeated entry is copied from the last observation as it
    /// was (noise and mirroring included), so it is neither measured anew
    /// nor mirrored again.
    pub const fn previous_of(self) -> Option<ObservationField> {
        use ObservationField as F;
        match self {
            F::PreviousCuboidRelVelocityX => Some(F::CuboidRelVelocityX),
            F::PreviousCuboidRelVelocityY => Some(F::CuboidRelVelocityY),
            F::PreviousCuboidRelVelocityZ => Some(F::CuboidRelVelocityZ),
            F::PreviousCuboidRelAngularVelocityX => Some(F::CuboidRelAngularVelocityX),
            F::PreviousCuboidRelAngularVelocityY => Some(F::CuboidRelAngularVelocityY),
            F::PreviousCuboidRelAngularVelocityZ => Some(F::CuboidRelAngularVelocityZ),
            F::PreviousEeAngularSpeed => Some(F::EeAngularSpeed),
            _ => None,
        }
    }

    /// Whether the entry changes sign in a scene's mirror image (the path
    /// run toward −s instead of +s, everything else reflected through the
    /// plane across the path's axis at its vertex): the components of the
    /// cuboid's offset, axis and relative velocity along the end effector's
    /// y (at the start, the path's axis), and of its relative angular
    /// velocity (a pseudovector) about the end effector's x and z. The
    /// entries along the path (`tool_y`, `ee_angle`, `tool_speed`,
    /// `ee_angular_speed`) are given with the direction already, like the
    /// action. `robust_mirrored` multiplies these by the path's direction.
    pub const fn is_direction_odd(self) -> bool {
        matches!(
            self,
            Self::CuboidOffsetY
                | Self::CuboidAxisY
                | Self::CuboidRelVelocityY
                | Self::CuboidRelAngularVelocityX
                | Self::CuboidRelAngularVelocityZ
        )
    }
}

/// Which observation vector the environment produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationPreset {
    /// `[tool_y]`: the tool point's y, as in the report.
    Report,
    /// Everything the collar and the cuboid do; see [`ObservationPreset::fields`].
    Full,
    /// `full` and what a work cell knows of each episode's scene: the path's
    /// parameters and the cuboid's nominal size (not friction, not mass).
    Robust,
    /// `robust` and the arm's own motion (the tool's speed along the path,
    /// the end effector's turn rate) and the hold timer's progress: what the
    /// robot's controller knows of its own state.
    RobustMotion,
    /// `robust_motion` with the path's direction mirrored out: every
    /// [`ObservationField::is_direction_odd`] entry is multiplied by the
    /// path's direction and `path_direction` is left out, so that a scene
    /// and its mirror image (the path toward −s) look the same to the
    /// policy, as its action already is: it cannot learn a good side and a
    /// bad one. What still tells the sides apart is the arm's own
    /// asymmetry (where the scene is relative to its base: `path_yaw`, the
    /// vertex offsets).
    RobustMirrored,
    /// `robust_mirrored` and a step of history: the cuboid's relative
    /// velocity and angular velocity and the end effector's turn rate as
    /// observed one control step earlier ([`ObservationField::previous_of`]),
    /// so that the policy sees how they change (a slip starting, the phase
    /// of a rocking cuboid), which no entry of one moment shows.
    RobustHistory,
}

const REPORT_FIELDS: &[ObservationField] = &[ObservationField::ToolY];

/// `full`: what the collar and the cuboid do.
const FULL_FIELDS: &[ObservationField] = {
    use ObservationField as F;
    &[
        F::ToolY,
        F::EeAngle,
        F::CuboidOffsetX,
        F::CuboidOffsetY,
        F::CuboidOffsetZ,
        F::CuboidAxisX,
        F::CuboidAxisY,
        F::CuboidAxisZ,
        F::CuboidRelVelocityX,
        F::CuboidRelVelocityY,
        F::CuboidRelVelocityZ,
        F::CuboidRelAngularVelocityX,
        F::CuboidRelAngularVelocityY,
        F::CuboidRelAngularVelocityZ,
        F::TouchingEndEffector,
        F::TouchingDesk,
    ]
};

/// What `robust` adds to `full`: the episode's path and cuboid.
const SCENE_FIELDS: &[ObservationField] = {
    use ObservationField as F;
    &[
        F::PathCurvature,
        F::PathDirection,
        F::PathYaw,
        F::PathVertexOffsetX,
        F::PathVertexOffsetY,
        F::CuboidSide,
        F::CuboidLength,
    ]
};

/// `a` then `b`, as an array of `N = a.len() + b.len()` fields (checked at compile time).
const fn concat<const N: usize>(a: &[ObservationField], b: &[ObservationField]) -> [ObservationField; N] {
    assert!(a.len() + b.len() == N, "N must be the sum of the two lengths");
    let mut out = [ObservationField::ToolY; N];
    let mut i = 0;
    while i < a.len() {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - a.len()];
        i += 1;
    }
    out
}

/// `robust`: `full`, then the episode's path and cuboid.
const ROBUST_FIELDS: &[ObservationField] =
    &concat::<{ FULL_FIELDS.len() + SCENE_FIELDS.len() }>(FULL_FIELDS, SCENE_FIELDS);

/// What `robust_motion` adds to `robust`: the arm's own motion and the hold timer.
const MOTION_FIELDS: &[ObservationField] =
    &[ObservationField::ToolSpeed, ObservationField::EeAngularSpeed, ObservationField::HoldProgress];

/// `robust_motion`: `robust`, then the arm's motion and the hold timer.
const ROBUST_MOTION_FIELDS: &[ObservationField] =
    &concat::<{ ROBUST_FIELDS.len() + MOTION_FIELDS.len() }>(ROBUST_FIELDS, MOTION_FIELDS);

/// `fields` without `path_direction`, in their order (`N`: how many are left,
/// checked at compile time).
const fn without_direction<const N: usize>(fields: &[ObservationField]) -> [ObservationField; N] {
    let mut out = [ObservationField::ToolY; N];
    let (mut i, mut k) = (0, 0);
    while i < fields.len() {
        if !matches!(fields[i], ObservationField::PathDirection) {
            assert!(k < N, "N must be the fields' count without path_direction");
            out[k] = fields[i];
            k += 1;
        }
        i += 1;
    }
    assert!(k == N, "N must be the fields' count without path_direction");
    out
}

/// `robust_mirrored`: `robust_motion` without `path_direction` (the
/// direction-odd entries mirrored by the environment).
const ROBUST_MIRRORED_FIELDS: &[ObservationField] =
    &without_direction::<{ ROBUST_MOTION_FIELDS.len() - 1 }>(ROBUST_MOTION_FIELDS);

/// What `robust_history` adds to `robust_mirrored`: entries of the previous control step.
const HISTORY_FIELDS: &[ObservationField] = {
    use ObservationField as F;
    &[
        F::PreviousCuboidRelVelocityX,
        F::PreviousCuboidRelVelocityY,
        F::PreviousCuboidRelVelocityZ,
        F::PreviousCuboidRelAngularVelocityX,
        F::PreviousCuboidRelAngularVelocityY,
        F::PreviousCuboidRelAngularVelocityZ,
        F::PreviousEeAngularSpeed,
    ]
};

/// `robust_history`: `robust_mirrored`, then a step of history.
const ROBUST_HISTORY_FIELDS: &[ObservationField] =
    &concat::<{ ROBUST_MIRRORED_FIELDS.len() + HISTORY_FIELDS.len() }>(ROBUST_MIRRORED_FIELDS, HISTORY_FIELDS);

impl ObservationPreset {
    /// Every preset.
    pub const ALL: [ObservationPreset; 6] =
        [Self::Report, Self::Full, Self::Robust, Self::RobustMotion, Self::RobustMirrored, Self::RobustHistory];

    /// The preset's entries, in order: entry i of the observation vector is
    /// `fields()[i]`.
    pub const fn fields(self) -> &'static [ObservationField] {
        match self {
            Self::Report => REPORT_FIELDS,
            Self::Full => FULL_FIELDS,
            Self::Robust => ROBUST_FIELDS,
            Self::RobustMotion => ROBUST_MOTION_FIELDS,
            Self::RobustMirrored => ROBUST_MIRRORED_FIELDS,
            Self::RobustHistory => ROBUST_HISTORY_FIELDS,
        }
    }

    /// Length of the observation vector.
    pub const fn dim(self) -> usize {
        self.fields().len()
    }

    /// The entries' names, in order.
    pub fn field_names(self) -> Vec<&'static str> {
        self.fields().iter().map(|f| f.name()).collect()
    }

    /// The preset's name as written in config files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Report => "report",
            Self::Full => "full",
            Self::Robust => "robust",
            Self::RobustMotion => "robust_motion",
            Self::RobustMirrored => "robust_mirrored",
            Self::RobustHistory => "robust_history",
        }
    }

    /// Whether the environment multiplies the
    /// [`ObservationField::is_direction_odd`] entries by the path's
    /// direction (`robust_mirrored`, `robust_history`).
    pub const fn mirrors_direction(self) -> bool {
        matches!(self, Self::RobustMirrored | Self::RobustHistory)
    }
}

/// The observation preset and the scales that bring each entry to order one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationConfig {
    /// Which entries, in which order: [`ObservationPreset::fields`].
    pub preset: ObservationPreset,
    /// y is reported as (y − y_start) / this (m).
    pub y_scale_m: f64,
    /// Angles are divided by this (rad).
    pub angle_scale_rad: f64,
    /// Positions relative to the tool point are divided by this (m).
    pub offset_scale_m: f64,
    /// Relative velocities are divided by this (m/s).
    pub velocity_scale_m_s: f64,
    /// Relative angular velocities are divided by this (rad/s).
    pub angular_velocity_scale_rad_s: f64,
    /// Standard deviation of the Gaussian noise on every measured entry
    /// ([`ObservationField::is_measured`]), in the observation's units (each
    /// entry already divided by its scale), drawn anew every step from the
    /// episode's seed. What the work cell knows exactly (the path, the
    /// cuboid's nominal size) and the contact flags carry none. 0: exact.
    pub noise_std: f64,
}

impl Validate for ObservationConfig {
    fn validate(&self, p: &str) -> Result<(), InvalidValue> {
        positive(p, "y_scale_m", self.y_scale_m)?;
        positive(p, "angle_scale_rad", self.angle_scale_rad)?;
        positive(p, "offset_scale_m", self.offset_scale_m)?;
        positive(p, "velocity_scale_m_s", self.velocity_scale_m_s)?;
        positive(p, "angular_velocity_scale_rad_s", self.angular_velocity_scale_rad_s)?;
        super::validate::in_range(p, "noise_std", self.noise_std, 0.0, 1.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_fits_the_message_layouts_and_names_each_field_once() {
        for preset in ObservationPreset::ALL {
            assert!(preset.dim() <= MAX_OBSERVATION_DIM, "{preset:?} has {} entries", preset.dim());
            let mut names = preset.field_names();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), preset.dim(), "{preset:?} lists a field twice");
        }
        let mut all: Vec<&str> = ObservationField::ALL.iter().map(|f| f.name()).collect();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), ObservationField::ALL.len(), "two fields share a name");
    }

    #[test]
    fn an_entry_of_the_previous_step_repeats_one_of_its_own_preset() {
        for preset in ObservationPreset::ALL {
            for field in preset.fields() {
                if let Some(base) = field.previous_of() {
                    assert!(preset.fields().contains(&base), "{preset:?}: {field:?} repeats {base:?}, which it lacks");
                    assert!(base.previous_of().is_none(), "{field:?} repeats a repeated entry");
                    assert!(!field.is_measured() && !field.is_direction_odd(), "{field:?} is copied as observed");
                }
            }
        }
        let has_history = |p: ObservationPreset| p.fields().iter().any(|f| f.previous_of().is_some());
        assert!(has_history(ObservationPreset::RobustHistory));
        assert!(!has_history(ObservationPreset::RobustMirrored));
        assert_eq!(ObservationPreset::RobustHistory.dim(), MAX_OBSERVATION_DIM);
    }
}
