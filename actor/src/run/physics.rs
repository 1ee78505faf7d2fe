//! The physics source of `actor run` ([`Physics`]): each step chosen by
//! the current policy's *sampled* action in the rapier environment, and
//! evaluations and animations run in a second environment, so the training
//! episodes in progress are untouched.
//!
//! Sampling: noise from a ChaCha8 stream seeded by (seed, actor id);
//! training episode i of actor a starts from episode i of
//! `SeedSet::training(seed, a)` (`grasp_protocol::seeds`: never an
//! evaluation's seed) and draws from the training ranges
//! (`Environment::for_training`: `Config::for_training`, and a share of
//! episodes at the nominal geometry), evaluations from the judged ones; a
//! share of training episodes may replay an earlier one's failed draw
//! ([`FailedDraws`]). An evaluation of the report's scene
//! ([`EvaluationScene::FixedScene`], the stop's check) runs in a third
//! environment, built for its friction. With
//! `--record FILE` every fragment is also appended to a recording
//! ([`crate::recording`]) that `actor replay` plays back.

use grasp_protocol::config::{Config, ACTION_DIM, MAX_OBSERVATION_DIM};
use grasp_protocol::evaluation::{EpisodeOutcome, EvaluationRequest, EvaluationScene, EvaluationTotals};
use grasp_protocol::policy::{gaussian_log_prob, PolicyScratch, PolicySnapshot};
use grasp_protocol::seeds::SeedSet;
use grasp_protocol::transport::{BatchWriter, EpisodeSummary, StepEnd};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::error::ActorRunError;
use super::failed_draws::{EpisodeStart, FailedDraws, ReplayedDraws};
use super::source::{Filled, StepSource};
use crate::env::{Environment, EpisodeEnd, UnservableDraws};
use crate::eval::{evaluate, evaluate_observed, outcome_of};
use crate::policy::LearnedPolicy;
use crate::recording::{RecordedEnd, RecordedEpisode, RecordedFragment, RecordedStep, RecordingWriter};
use crate::render::{Animation, Recorder};

/// An actor's environments, sampling noise and training episodes.
pub struct Physics {
    config: Config,
    actor_id: u32,
    env: Environment,
    eval_env: Option<Environment>,
    /// The report's scene at the collar friction it was built for (μ), for
    /// [`EvaluationScene::FixedScene`] requests; rebuilt when μ changes.
    fixed_scene_env: Option<(f64, Environment)>,
    /// What the fixed-scene environments replaced so far counted.
    replaced_unservable: UnservableDraws,
    scratch: PolicyScratch,
    rng: ChaCha8Rng,
    training_seeds: SeedSet,
    /// Fresh training draws taken so far: the next fresh episode is this
    /// index of `training_seeds`.
    fresh_episodes: u64,
    /// Where the training episode in progress started from.
    episode_start: EpisodeStart,
    /// Failed training draws waiting to be replayed.
    failed_draws: FailedDraws,
    episode_return: f64,
    episode_length: u64,
    /// `--record`: the file and the fragment being filled.
    recording: Option<(RecordingWriter, RecordedFragment)>,
}

impl Physics {
    /// Actor `actor_id`'s source with sampling seed `seed`; with `record`,
    /// every fragment is also appended to that recording.
    pub fn new(
        config: &Config,
        actor_id: u32,
        seed: u64,
        record: Option<RecordingWriter>,
    ) -> Result<Self, ActorRunError> {
        // Training episodes draw the training ranges
        // (`randomisation.training_end_effector_friction`, and
        // `training_nominal_scene_share` of them at the nominal geometry);
        // evaluations, in `eval_env`, the judged ones.
        let mut env = Environment::for_training(config)?;
        let training_seeds = SeedSet::training(seed, actor_id);
        let episode_start = EpisodeStart { seed: training_seeds.episode_seed(0), replays: 0 };
        env.reset(episode_start.seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from(actor_id));
        Ok(Self {
            config: config.clone(),
            actor_id,
            env,
            eval_env: None,
            fixed_scene_env: None,
            replaced_unservable: UnservableDraws::default(),
            scratch: PolicyScratch::default(),
            rng,
            training_seeds,
            fresh_episodes: 1,
            episode_start,
            failed_draws: FailedDraws::new(config.randomisation.as_ref()),
            episode_return: 0.0,
            episode_length: 0,
            recording: record.map(|w| (w, RecordedFragment::default())),
        })
    }

    /// Ends the training episode in progress (`success`: whether it
    /// succeeded) and starts the next: a waiting failed draw, with
    /// `randomisation.training_failed_draw_share`, else the next fresh one.
    fn next_episode(&mut self, success: bool) {
        self.failed_draws.record(self.episode_start, success);
        let (seeds, fresh) = (&self.training_seeds, &mut self.fresh_episodes);
        self.episode_start = self.failed_draws.next_start(&mut self.rng, || {
            *fresh += 1;
            seeds.episode_seed(*fresh - 1)
        });
        if self.episode_start.replays > 0 {
            let replayed = self.failed_draws.replayed();
            tracing::debug!(
                actor_id = self.actor_id,
                seed = self.episode_start.seed,
                replay = self.episode_start.replays,
                replayed = replayed.episodes,
                successes = replayed.successes,
                waiting = self.failed_draws.waiting(),
                "a failed training draw replayed"
            );
        }
        self.env.reset(self.episode_start.seed);
    }

    /// The environment drawn evaluations and renders run in (built on first use).
    fn eval_env(&mut self) -> Result<&mut Environment, ActorRunError> {
        Ok(match &mut self.eval_env {
            Some(env) => env,
            slot => slot.insert(Environment::new(&self.config)?),
        })
    }

    /// The environment of evaluations and renders in `scene`: the drawn
    /// one, or the report's scene at the requested collar friction
    /// ([`crate::sweep::at_scene`], as `actor sweep --fixed-scene` builds it).
    fn scene_env(&mut self, scene: EvaluationScene) -> Result<&mut Environment, ActorRunError> {
        let EvaluationScene::FixedScene { end_effector_friction } = scene else {
            return self.eval_env();
        };
        if self.fixed_scene_env.as_ref().is_none_or(|(mu, _)| *mu != end_effector_friction) {
            let env = Environment::new(&crate::sweep::at_scene(&self.config, scene))?;
            if let Some((_, old)) = self.fixed_scene_env.replace((end_effector_friction, env)) {
                self.replaced_unservable.add(&old.unservable_draws());
            }
        }
        Ok(&mut self.fixed_scene_env.as_mut().expect("built above").1)
    }
}

impl StepSource for Physics {
    fn fill(&mut self, batch: &mut BatchWriter<'_>, policy: &PolicySnapshot) -> Result<Filled, ActorRunError> {
        let dim = self.config.observation.preset.dim();
        let max_abs = self.config.transport.max_abs_action as f32;
        let mut observation = [0.0f32; MAX_OBSERVATION_DIM];
        let (mut mean, mut std) = ([0.0f32; ACTION_DIM], [0.0f32; ACTION_DIM]);
        let mut filled = Filled::default();
        while !batch.is_full() {
            observation[..dim].copy_from_slice(self.env.observation());
            let obs = &observation[..dim];
            let privileged = self.env.privileged();
            if let Err(e) = policy.action_mean_std_into(obs, &mut self.scratch, &mut mean, &mut std) {
                unreachable!("the policy's layout was checked against the config: {e}");
            }
            // The Gaussian sample, stored unclipped (the environment clips
            // what it applies); only absurd values are bounded, so that the
            // learner's range check never drops a whole batch.
            let mut action = [0.0f32; ACTION_DIM];
            for i in 0..ACTION_DIM {
                let noise: f32 = self.rng.sample(StandardNormal);
                action[i] = (mean[i] + std[i] * noise).clamp(-max_abs, max_abs);
            }
            let log_prob = gaussian_log_prob(&action, &mean, &std);
            let outcome = self.env.step([f64::from(action[0]), f64::from(action[1])]);
            filled.steps += 1;
            self.episode_return += outcome.reward;
            self.episode_length += 1;
            let summary = EpisodeSummary {
                episode_return: self.episode_return,
                length_steps: self.episode_length,
                success: outcome.end == Some(EpisodeEnd::Success),
            };
            let end = if outcome.terminal {
                StepEnd::Terminal(summary)
            } else if outcome.truncated {
                StepEnd::Truncated { next_observation: self.env.observation(), episode: summary }
            } else {
                StepEnd::Continues
            };
            if let Some((_, fragment)) = &mut self.recording {
                let episode = RecordedEpisode {
                    episode_return: summary.episode_return,
                    length_steps: summary.length_steps,
                    outcome: outcome.end.as_ref().map_or(EpisodeOutcome::TimeLimit, outcome_of),
                };
                let end = match end {
                    StepEnd::Continues => RecordedEnd::Continues,
                    StepEnd::Terminal(_) => RecordedEnd::Terminal(episode),
                    StepEnd::Truncated { next_observation, .. } => {
                        RecordedEnd::Truncated { next_observation: next_observation.to_vec(), episode }
                    }
                };
                let reward = outcome.reward as f32;
                fragment.steps.push(RecordedStep {
                    observation: obs.to_vec(),
                    privileged,
                    action,
                    log_prob,
                    reward,
                    end,
                });
            }
            batch.push(obs, privileged, action, log_prob, outcome.reward as f32, end)?;
            if outcome.terminal || outcome.truncated {
                filled.episodes += 1;
                self.episode_return = 0.0;
                self.episode_length = 0;
                self.next_episode(summary.success);
            }
        }
        if let Some((writer, fragment)) = &mut self.recording {
            writer.append(fragment)?;
            fragment.steps.clear();
        }
        Ok(filled)
    }

    fn final_observation(&self) -> &[f32] {
        self.env.observation()
    }

    fn evaluate(
        &mut self,
        policy: PolicySnapshot,
        request: &EvaluationRequest,
    ) -> Result<EvaluationTotals, ActorRunError> {
        let env = self.scene_env(request.scene)?;
        let mut learned = LearnedPolicy::from_snapshot(policy);
        Ok(evaluate(env, &mut learned, request, None).expect("evaluation without a trace does no I/O"))
    }

    fn render(
        &mut self,
        policy: PolicySnapshot,
        request: &EvaluationRequest,
    ) -> Result<Option<Animation>, ActorRunError> {
        let period = self.config.physics.control_period_s;
        let render_config = self.config.render.clone();
        let actor_id = self.actor_id;
        let env = self.scene_env(request.scene)?;
        let mut learned = LearnedPolicy::from_snapshot(policy);
        let mut recorder = Recorder::new();
        evaluate_observed(env, &mut learned, request, &mut [&mut recorder])
            .expect("recording an evaluation does no I/O");
        match recorder.into_recording().render(&render_config, period) {
            Ok(a) => Ok(Some(a)),
            Err(e) => {
                tracing::warn!(actor_id, error = %e, "cannot draw the requested animation");
                Ok(None)
            }
        }
    }

    fn replayed_draws(&self) -> ReplayedDraws {
        self.failed_draws.replayed()
    }

    fn unservable_draws(&self) -> UnservableDraws {
        let mut unservable = self.env.unservable_draws();
        unservable.add(&self.replaced_unservable);
        let others = [self.eval_env.as_ref(), self.fixed_scene_env.as_ref().map(|(_, e)| e)];
        for e in others.into_iter().flatten() {
            unservable.add(&e.unservable_draws());
        }
        unservable
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use grasp_protocol::config::Config;
    use grasp_protocol::evaluation::EvaluationScene;
    use grasp_protocol::seeds::SeedSet;

    use super::Physics;
    use crate::run::source::StepSource;

    /// robust.toml with training and judged collar friction apart:
    /// training [1.5, 1.6], judged [0.2, 0.3].
    fn apart() -> Config {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml");
        let mut config = Config::load(&path).expect("robust.toml loads");
        let r = config.randomisation.as_mut().expect("robust.toml has [randomisation]");
        r.end_effector_friction = [0.2, 0.3];
        r.training_end_effector_friction = [1.5, 1.6];
        config
    }

    #[test]
    fn training_episodes_draw_the_training_range_and_evaluations_the_judged_one() {
        let mut physics = Physics::new(&apart(), 0, 7, None).expect("the source builds");
        for i in 0..20 {
            physics.env.reset(physics.training_seeds.episode_seed(i));
            let mu = physics.env.draw().end_effector_friction;
            assert!((1.5..=1.6).contains(&mu), "training episode {i} drew the collar's μ {mu}");
            // The critic's privileged friction is the one the episode runs with.
            assert_eq!(physics.env.privileged()[0], mu as f32, "training episode {i}");
        }
        let seeds = SeedSet::study(0);
        let eval = physics.eval_env().expect("the evaluation environment builds");
        for i in 0..20 {
            eval.reset(seeds.episode_seed(i));
            let mu = eval.draw().end_effector_friction;
            assert!((0.2..=0.3).contains(&mu), "evaluation episode {i} drew the collar's μ {mu}");
        }
    }

    /// The fixed scene's planned path: what a draw at the nominal geometry plans.
    fn nominal_path(config: &Config) -> crate::control::PathSummary {
        let mut env = crate::env::Environment::new(&config.at_fixed_scene()).expect("the fixed scene builds");
        env.reset(1);
        env.draw().path
    }

    /// Whether `draw` stands at robust.toml's nominal geometry: its
    /// `[scene]` cuboid (size and mass), on the spot, unturned, under the
    /// path of `[path]` toward +s.
    fn at_nominal_geometry(
        config: &Config,
        path: &crate::control::PathSummary,
        draw: &crate::env::EpisodeDraw,
    ) -> bool {
        draw.cuboid_size_m == config.scene.cuboid_size_m
            && draw.cuboid_mass_kg == config.scene.cuboid_mass_kg
            && &draw.path == path
    }

    #[test]
    fn a_share_of_training_episodes_stands_at_the_nominal_scene_and_no_evaluation_does() {
        let mut config = apart();
        let r = config.randomisation.as_mut().expect("robust.toml has [randomisation]");
        r.training_nominal_scene_share = 0.25;
        let mut physics = Physics::new(&config, 0, 7, None).expect("the source builds");
        let path = nominal_path(&config);
        let n = 400;
        let mut nominal = 0;
        for i in 0..n {
            physics.env.reset(physics.training_seeds.episode_seed(i));
            let draw = physics.env.draw().clone();
            // Frictions stay drawn at the nominal geometry too.
            assert!((1.5..=1.6).contains(&draw.end_effector_friction), "training episode {i}: {draw:?}");
            if at_nominal_geometry(&config, &path, &draw) {
                nominal += 1;
            }
        }
        // Binomial(400, 0.25): mean 100, std 8.7; 60..140 is beyond 4.5 std.
        assert!((60..=140).contains(&nominal), "{nominal} of {n} training episodes at the nominal geometry");
        let seeds = SeedSet::study(0);
        let eval = physics.eval_env().expect("the evaluation environment builds");
        for i in 0..200 {
            eval.reset(seeds.episode_seed(i));
            assert!(
                !at_nominal_geometry(&config, &path, eval.draw()),
                "evaluation episode {i} stood at the nominal scene"
            );
        }
    }

    /// A request of the report's scene (the stop's check) stands at the
    /// nominal geometry with the collar at the requested μ, whatever the
    /// judged range; drawn requests after it still draw the judged range.
    #[test]
    fn a_fixed_scene_evaluation_stands_at_the_report_scene_with_the_requested_collar_friction() {
        let config = apart();
        let path = nominal_path(&config);
        let mut physics = Physics::new(&config, 0, 7, None).expect("the source builds");
        let seeds = SeedSet::fixed_scene_stopping(1000);
        for mu in [0.9, 0.5, 0.9] {
            let env = physics.scene_env(EvaluationScene::FixedScene { end_effector_friction: mu }).unwrap();
            for i in 0..20 {
                env.reset(seeds.episode_seed(i));
                let draw = env.draw();
                assert_eq!(draw.end_effector_friction, mu, "episode {i}");
                assert!(at_nominal_geometry(&config, &path, draw), "episode {i} at μ {mu}: {draw:?}");
            }
        }
        let drawn = physics.scene_env(EvaluationScene::Drawn).unwrap();
        for i in 0..20 {
            drawn.reset(seeds.episode_seed(i));
            let mu = drawn.draw().end_effector_friction;
            assert!((0.2..=0.3).contains(&mu), "drawn episode {i} drew the collar's μ {mu}");
        }
    }

    #[test]
    fn equal_ranges_draw_the_same_scenes_in_training_and_evaluation() {
        let mut config = apart();
        let r = config.randomisation.as_mut().expect("robust.toml has [randomisation]");
        r.training_end_effector_friction = r.end_effector_friction;
        // A zero share draws what training drew before the key existed.
        r.training_nominal_scene_share = 0.0;
        let mut physics = Physics::new(&config, 0, 7, None).expect("the source builds");
        let study = SeedSet::study(0).episode_seed(3);
        let training: Vec<u64> = (0..20).map(|i| physics.training_seeds.episode_seed(i)).collect();
        for seed in std::iter::once(study).chain(training) {
            physics.env.reset(seed);
            let trained = physics.env.draw().clone();
            let eval = physics.eval_env().expect("the evaluation environment builds");
            eval.reset(seed);
            assert_eq!(eval.draw(), &trained, "seed {seed}: one seed, one scene, whichever environment draws it");
        }
    }

    /// With share 1 a failed training episode's draw comes back, replays
    /// times, then fresh draws resume where they left off; a success is
    /// never replayed; and with share 0 the seeds are the fresh sequence.
    #[test]
    fn failed_training_draws_are_replayed_and_successes_are_not() {
        let mut config = apart();
        let r = config.randomisation.as_mut().expect("robust.toml has [randomisation]");
        r.training_failed_draw_share = 1.0;
        r.training_failed_draw_replays = 2;
        let mut physics = Physics::new(&config, 0, 7, None).expect("the source builds");
        let seeds = physics.training_seeds;
        let first = physics.env.draw().clone();
        physics.next_episode(false);
        assert_eq!(physics.env.draw(), &first, "the failed draw, replayed");
        physics.next_episode(false);
        assert_eq!(physics.env.draw(), &first, "the failed draw, replayed a second time");
        physics.next_episode(false);
        assert_eq!(physics.episode_start.seed, seeds.episode_seed(1), "two replays, then the next fresh draw");
        physics.next_episode(true);
        assert_eq!(physics.episode_start.seed, seeds.episode_seed(2), "a success waits for no replay");
        assert_eq!(physics.replayed_draws(), super::ReplayedDraws { episodes: 2, successes: 0 });

        let mut off = Physics::new(&apart(), 0, 7, None).expect("the source builds");
        for i in 1..10 {
            off.next_episode(false);
            assert_eq!(off.episode_start.seed, seeds.episode_seed(i), "share 0: episode {i} is fresh");
        }
        assert_eq!(off.replayed_draws(), super::ReplayedDraws::default());
    }
}
