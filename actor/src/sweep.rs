//! The sweeps (`actor sweep`, `deploy/sweep.sh`): a policy's success rate
//! against one [`Knob`] (the friction coefficient μ, the joint acceleration
//! limit, the action delay), and how it picks at each value.
//!
//! The report (its sections 5 and 6) guessed that at μ 0.7 its policy picks
//! "almost merely by rotating" and that lower friction would force it to
//! follow the parabola. Each point of a sweep answers with measures of its
//! successful episodes ([`EpisodePick`], measured by [`PickRecorder`] as the
//! evaluation loop runs them):
//! - how far the tool point progressed along the planned path before the
//!   cuboid left the desk, and how far it moved in all over that time;
//! - the peak angular speed of the end effector.
//!
//! μ is the report's "friction coefficient of the end effector": the
//! friction of the cuboid–collar pair ([`with_friction`]); the desk's stays
//! as the preset has it. A preset with `[randomisation]` keeps drawing
//! everything else (desk friction, size, mass, start, path) per episode; the
//! fixed scene stays fixed. The control loop's two knobs are those of the
//! robot's speedj over RTDE (docs/simulation.md, "The control loop"):
//! [`with_knob`] says where each value goes. Episode i of every point
//! starts from episode i of the same study seed set, so two points of one
//! sweep differ in the knob alone.

use grasp_protocol::config::{Config, RandomisationConfig};
use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationRequest, EvaluationScene, EvaluationTotals};
use grasp_protocol::sweep::{Knob, Spread, SweepPoint};

use nalgebra::Point3;

use crate::env::{Environment, StepOutcome};
use crate::eval::{evaluate_observed, outcome_of, EpisodeObserver};
use crate::policy::Policy;

/// `config` with the friction coefficient of the cuboid–end-effector pair
/// set to `friction` and the cuboid–desk pair's left as it was: in the fixed
/// scene (pairs take the smaller of their two values) the desk's coefficient
/// becomes the desk pair's, the cuboid's `max(friction, desk pair)` and the
/// end effector's `friction`; in a
/// preset with `[randomisation]` the pair's range becomes `[friction, friction]`.
pub fn with_friction(config: &Config, friction: f64) -> Config {
    let mut config = config.clone();
    let scene = &mut config.scene;
    let desk_pair = scene.desk_friction.min(scene.cuboid_friction);
    scene.desk_friction = desk_pair;
    scene.cuboid_friction = friction.max(desk_pair);
    scene.end_effector_friction = friction;
    if let Some(r) = config.randomisation.as_mut() {
        r.end_effector_friction = [friction, friction];
        r.training_end_effector_friction = [friction, friction];
    }
    config
}

/// `config` as an evaluation in `scene` runs it: as it is for drawn
/// episodes; for [`EvaluationScene::FixedScene`] the report's scene
/// ([`Config::at_fixed_scene`]) with the collar at its friction
/// ([`with_friction`]), what `actor sweep --fixed-scene` runs at that μ.
pub fn at_scene(config: &Config, scene: EvaluationScene) -> Config {
    match scene {
        EvaluationScene::Drawn => config.clone(),
        EvaluationScene::FixedScene { end_effector_friction } => {
            with_friction(&config.at_fixed_scene(), end_effector_friction)
        }
    }
}

/// `config` with `knob` at `value`: the friction as [`with_friction`] sets
/// it; the acceleration limit as `control.joint_acceleration_limit_rad_s2`
/// and the delay as `control.action_delay_s`, or, in a preset with
/// `[randomisation]` (which draws both), as the range `[value, value]`.
pub fn with_knob(config: &Config, knob: Knob, value: f64) -> Config {
    match knob {
        Knob::Friction => with_friction(config, value),
        Knob::JointAccelerationLimit => drawn_or_set(
            config,
            value,
            |r| &mut r.joint_acceleration_limit_rad_s2,
            |c| &mut c.control.joint_acceleration_limit_rad_s2,
        ),
        Knob::ActionDelay => drawn_or_set(config, value, |r| &mut r.action_delay_s, |c| &mut c.control.action_delay_s),
    }
}

/// `config` with a control-loop value fixed at `value`: its drawn range
/// (`range`) as `[value, value]` in a preset with `[randomisation]`, else
/// its `[control]` key (`key`).
fn drawn_or_set(
    config: &Config,
    value: f64,
    range: fn(&mut RandomisationConfig) -> &mut [f64; 2],
    key: fn(&mut Config) -> &mut f64,
) -> Config {
    let mut config = config.clone();
    match config.randomisation.as_mut() {
        Some(r) => *range(r) = [value, value],
        None => *key(&mut config) = value,
    }
    config
}

/// How one episode picked, measured after every control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodePick {
    /// How the episode ended.
    pub outcome: EpisodeOutcome,
    /// Progress of the tool point along the planned path (its `s`, counted
    /// in the path's direction of travel) from the start to the last step
    /// at which the cuboid touched the desk (m); `None` when it touched the
    /// desk at the episode's end.
    pub path_progress_before_lift_off_m: Option<f64>,
    /// Distance the tool point moved over the same steps (m): equal to the
    /// progress for a tool that only ever moves forward along the path.
    pub tool_travel_before_lift_off_m: Option<f64>,
    /// The end effector's largest angular speed over the episode (rad/s).
    pub peak_angular_speed_rad_s: f64,
}

/// The episode being measured by a [`PickRecorder`].
#[derive(Debug, Clone, Copy)]
struct Running {
    direction: f64,
    start_s_m: f64,
    previous: Point3<f64>,
    travel_m: f64,
    /// Progress and travel at the last step the cuboid touched the desk.
    at_last_touch_m: (f64, f64),
    peak_angular_speed_rad_s: f64,
}

/// Measures how each episode of an evaluation picks
/// ([`crate::eval::evaluate_observed`]), one [`EpisodePick`] per episode.
#[derive(Debug, Default)]
pub struct PickRecorder {
    running: Option<Running>,
    /// The finished episodes, in order.
    pub picks: Vec<EpisodePick>,
}

impl EpisodeObserver for PickRecorder {
    fn episode_started(&mut self, _episode: u64, _seed: u64, env: &Environment) -> std::io::Result<()> {
        let tool = env.tool_point();
        self.running = Some(Running {
            direction: env.path().direction(),
            start_s_m: env.path().s_of(&tool),
            previous: tool,
            travel_m: 0.0,
            at_last_touch_m: (0.0, 0.0),
            peak_angular_speed_rad_s: 0.0,
        });
        Ok(())
    }

    fn step(&mut self, _: u64, _: u64, env: &Environment, outcome: &StepOutcome, _: f64) -> std::io::Result<()> {
        let Some(r) = self.running.as_mut() else { return Ok(()) };
        let tool = env.tool_point();
        r.travel_m += (tool - r.previous).norm();
        r.previous = tool;
        let touching_desk = outcome.info.status.touching_desk;
        if touching_desk {
            r.at_last_touch_m = (r.direction * (env.path().s_of(&tool) - r.start_s_m), r.travel_m);
        }
        r.peak_angular_speed_rad_s =
            r.peak_angular_speed_rad_s.max(env.scene().end_effector().angular_velocity_rad_s.norm());
        if let Some(end) = &outcome.end {
            let lifted = !touching_desk;
            self.picks.push(EpisodePick {
                outcome: outcome_of(end),
                path_progress_before_lift_off_m: lifted.then_some(r.at_last_touch_m.0),
                tool_travel_before_lift_off_m: lifted.then_some(r.at_last_touch_m.1),
                peak_angular_speed_rad_s: r.peak_angular_speed_rad_s,
            });
            self.running = None;
        }
        Ok(())
    }
}

/// The point of one policy's episodes at `knob` = `value`: their `totals`,
/// and the pick measures of the successful ones among `picks`.
pub fn point_of(
    label: &str,
    knob: Knob,
    value: f64,
    seed: u64,
    totals: EvaluationTotals,
    picks: &[EpisodePick],
) -> SweepPoint {
    let successes: Vec<&EpisodePick> = picks.iter().filter(|p| p.outcome == EpisodeOutcome::Success).collect();
    let measure = |f: &dyn Fn(&EpisodePick) -> Option<f64>| {
        Spread::of(&successes.iter().filter_map(|p| f(p)).collect::<Vec<_>>())
    };
    SweepPoint {
        label: label.to_owned(),
        knob,
        value,
        seed,
        totals,
        path_progress_before_lift_off_m: measure(&|p| p.path_progress_before_lift_off_m),
        tool_travel_before_lift_off_m: measure(&|p| p.tool_travel_before_lift_off_m),
        peak_angular_speed_rad_s: measure(&|p| Some(p.peak_angular_speed_rad_s)),
    }
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The config with the knob set is refused by the loader's rules.
    #[error("{} {value}: {message}", knob.name())]
    Value {
        /// The swept knob.
        knob: Knob,
        /// The value of the point.
        value: f64,
        /// What the config's rules say.
        message: String,
    },
    /// The environment could not be built for a point.
    #[error("{} {value}: building the environment: {source}", knob.name())]
    Environment {
        /// The swept knob.
        knob: Knob,
        /// The value of the point.
        value: f64,
        /// Why.
        #[source]
        source: crate::env::EnvError,
    },
}

/// Runs `request`'s episodes of `policy` at every value of `knob` in
/// `values` (each from the same seeds), calling `point` with each point as
/// it is done. Every value is checked by the config's rules before any
/// episode runs.
pub fn sweep(
    config: &Config,
    policy: &mut dyn Policy,
    label: &str,
    knob: Knob,
    values: &[f64],
    request: &EvaluationRequest,
    mut point: impl FnMut(SweepPoint),
) -> Result<(), SweepError> {
    let mut configs = Vec::with_capacity(values.len());
    for &value in values {
        let at = with_knob(config, knob, value);
        grasp_protocol::config::Validate::validate(&at, "").map_err(|e| SweepError::Value {
            knob,
            value,
            message: e.to_string(),
        })?;
        configs.push((value, at));
    }
    for (value, at) in configs {
        let mut env = Environment::new(&at).map_err(|source| SweepError::Environment { knob, value, source })?;
        let mut recorder = PickRecorder::default();
        let totals =
            evaluate_observed(&mut env, policy, request, &mut [&mut recorder]).expect("measuring picks does no I/O");
        point(point_of(label, knob, value, request.seeds.base_seed, totals, &recorder.picks));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_friction_sets_the_end_effector_pair_and_keeps_the_desk_pair() {
        let mut config =
            Config::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/config/fast.toml")))
                .unwrap();
        for (desk, cuboid) in [(0.5, 0.7), (0.9, 0.4)] {
            config.scene.desk_friction = desk;
            config.scene.cuboid_friction = cuboid;
            for mu in [0.1, 0.45, 0.7, 1.0] {
                let s = with_friction(&config, mu).scene;
                assert_eq!(s.end_effector_friction.min(s.cuboid_friction), mu, "desk {desk}, cuboid {cuboid}, mu {mu}");
                assert_eq!(
                    s.desk_friction.min(s.cuboid_friction),
                    desk.min(cuboid),
                    "desk {desk}, cuboid {cuboid}, mu {mu}"
                );
            }
        }
    }

    #[test]
    fn the_control_knobs_set_their_key_or_the_drawn_range_and_nothing_else() {
        let load = |name: &str| {
            Config::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config").join(name)).unwrap()
        };
        let fast = load("fast.toml");
        assert!(fast.randomisation.is_none());
        let a = with_knob(&fast, Knob::JointAccelerationLimit, 20.0);
        assert_eq!(a.control.joint_acceleration_limit_rad_s2, 20.0);
        let d = with_knob(&fast, Knob::ActionDelay, 0.016);
        assert_eq!(d.control.action_delay_s, 0.016);
        for (changed, key) in [(&a, "joint_acceleration_limit_rad_s2"), (&d, "action_delay_s")] {
            let mut back = changed.clone();
            back.control.joint_acceleration_limit_rad_s2 = fast.control.joint_acceleration_limit_rad_s2;
            back.control.action_delay_s = fast.control.action_delay_s;
            assert_eq!(back, fast, "{key} changes nothing else");
        }
        let robust = load("robust.toml");
        let d = with_knob(&robust, Knob::ActionDelay, 0.016);
        assert_eq!(d.randomisation.as_ref().unwrap().action_delay_s, [0.016, 0.016]);
        assert_eq!(d.control.action_delay_s, 0.0, "a preset that draws the delay takes it as a range");
        grasp_protocol::config::Validate::validate(&d, "").unwrap();
        let a = with_knob(&robust, Knob::JointAccelerationLimit, 20.0);
        assert_eq!(a.randomisation.as_ref().unwrap().joint_acceleration_limit_rad_s2, [20.0, 20.0]);
        assert_eq!(a.control.joint_acceleration_limit_rad_s2, 0.0, "a preset that draws the bound takes it as a range");
        grasp_protocol::config::Validate::validate(&a, "").unwrap();
        assert_eq!(with_knob(&robust, Knob::Friction, 0.4), with_friction(&robust, 0.4));
    }
}
