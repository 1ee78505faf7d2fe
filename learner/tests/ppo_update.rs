//! `ppo_update` as a whole on a tiny model whose every gradient is known by
//! hand: a linear Gaussian policy μ = w·x + b with a state-independent
//! log-std s, and a linear value V = u·x + c, for a 1-entry observation and
//! the 2-entry action. Flat parameters θ = [w0, w1, b0, b1, s0, s1, u, c].
//!
//! - one update checked against the gradient written out in f64 (advantage
//!   normalisation, clipped surrogate, entropy, value MSE, gradient-norm
//!   clipping, Adam's first step);
//! - advantage normalisation is per minibatch; a positive entropy coefficient
//!   raises the log-std; samples whose ratio is clipped give no gradient;
//! - a NaN in the batch skips exactly the minibatches that hold it, and an
//!   all-NaN batch fails with `UpdateError` instead of stepping; through the
//!   trainer, that ends the iteration with an error instead of a panic.

mod common;

use grasp_learner::model::ActorCritic;
use grasp_learner::ppo::adam::Adam;
use grasp_learner::ppo::update::{ppo_update, PpoBatch, UpdateError, UpdateStats};
use grasp_learner::rollout::RolloutSource;
use grasp_learner::toy::PointReachSource;
use grasp_learner::trainer::{IterationError, Learner};
use grasp_protocol::config::PpoConfig;
use grasp_protocol::policy::{Activation, MlpLayout, PolicyLayout, StdParameterisation};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::Tensor;

/// The starting parameters [w0, w1, b0, b1, s0, s1, u, c].
const THETA0: [f64; 8] = [0.3, -0.2, 0.1, 0.05, -0.5, 0.2, 0.7, -0.1];
/// Indices of the log-std entries in θ.
const LOG_STD: [usize; 2] = [4, 5];
/// Adam's step size in these tests.
const STEP_SIZE: f64 = 0.01;
/// Adam's ε where a test needs the step to show the gradient's size: with
/// ε = 1 the first step is lr·g/(|g| + 1) instead of about lr·sign(g).
const LARGE_EPSILON: f64 = 1.0;

/// One sample, in f64.
#[derive(Debug, Clone, Copy)]
struct Sample {
    x: f64,
    action: [f64; 2],
    /// π_θ0(a|x) / π_old(a|x): sets the old log-probability.
    ratio: f64,
    advantage: f64,
    ret: f64,
}

fn model(theta: &[f64; 8]) -> ActorCritic {
    let policy = PolicyLayout {
        observation_dim: 1,
        hidden_sizes: vec![],
        activation: Activation::Relu,
        action_dim: 2,
        std: StdParameterisation::StateIndependent,
    };
    let value = MlpLayout { input_dim: 1, hidden_sizes: vec![], activation: Activation::Relu, output_dim: 1 };
    let flat: Vec<f32> = theta.iter().map(|&t| t as f32).collect();
    ActorCritic::from_flat(policy, value, &flat[..6], &flat[6..])
}

fn weights(model: &ActorCritic) -> Vec<f64> {
    model.policy_flat().into_iter().chain(model.value_flat()).map(f64::from).collect()
}

/// log π_θ(a|x) of the diagonal Gaussian, in f64.
fn log_prob(theta: &[f64; 8], s: &Sample) -> f64 {
    (0..2)
        .map(|j| {
            let z = (s.action[j] - (theta[j] * s.x + theta[2 + j])) / theta[4 + j].exp();
            -0.5 * z * z - theta[4 + j] - 0.5 * (2.0 * std::f64::consts::PI).ln()
        })
        .sum()
}

/// The batch of `samples`, with old log-probabilities that give each its
/// ratio under [`THETA0`] and old values V_θ0(x).
fn batch(samples: &[Sample]) -> PpoBatch {
    let column = |f: &dyn Fn(&Sample) -> f64| -> Tensor {
        Tensor::from_slice(&samples.iter().map(|s| f(s) as f32).collect::<Vec<_>>())
    };
    let n = samples.len() as i64;
    PpoBatch {
        observations: column(&|s| s.x).view([n, 1]),
        value_inputs: None,
        actions: Tensor::from_slice(&samples.iter().flat_map(|s| s.action.map(|a| a as f32)).collect::<Vec<_>>())
            .view([n, 2]),
        old_log_probs: column(&|s| log_prob(&THETA0, s) - s.ratio.ln()),
        advantages: column(&|s| s.advantage),
        returns: column(&|s| s.ret),
        old_values: column(&|s| THETA0[6] * s.x + THETA0[7]),
    }
}

/// Six samples: ratio 1.5 with Â > 0 and ratio 0.5 with Â < 0 are clipped
/// (the clipped term wins); 1.1 and 0.95 lie inside [0.8, 1.2]; 1.5 with
/// Â < 0 and 0.6 with Â > 0 are outside but unclipped (the pessimistic
/// term is the unclipped one). The advantages keep their signs when
/// normalised (their mean is 0.25).
fn samples() -> Vec<Sample> {
    let s = |x, action, ratio, advantage, ret| Sample { x, action, ratio, advantage, ret };
    vec![
        s(-1.0, [0.2, -0.4], 1.5, 1.0, 0.5),
        s(-0.5, [-0.3, 0.1], 0.5, -0.5, -0.2),
        s(0.2, [0.5, 0.3], 1.1, 2.0, 1.0),
        s(0.6, [0.0, -0.2], 1.5, -1.5, 0.3),
        s(1.0, [0.4, 0.6], 0.6, 0.8, 0.9),
        s(1.5, [-0.1, -0.5], 0.95, -0.3, 1.2),
    ]
}

/// Indices of the clipped samples of [`samples`].
const CLIPPED: [usize; 2] = [0, 1];

/// report.toml's `[ppo]` with `epochs` epochs of `minibatch` samples and
/// no gradient-norm clipping, no entropy, no value clipping.
fn config(epochs: u64, minibatch: u64, normalise_advantages: bool) -> PpoConfig {
    let mut c = common::report_config().ppo;
    c.epochs_per_iteration = epochs;
    c.minibatch_size = minibatch;
    c.normalise_advantages = normalise_advantages;
    c.clip_gradient_norm = false;
    c.entropy_coefficient = 0.0;
    c.clip_value_loss = false;
    c.clip_epsilon = 0.2;
    c.value_loss_coefficient = 0.5;
    c
}

/// One `ppo_update` from [`THETA0`] with Adam's ε `epsilon` and the shuffle
/// seeded with `seed`: the new weights and the stats.
fn update(samples: &[Sample], config: &PpoConfig, epsilon: f64, seed: u64) -> (Vec<f64>, UpdateStats) {
    let net = model(&THETA0);
    let mut adam = Adam::new(&net.parameters(), config.adam_beta1, config.adam_beta2, epsilon);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let stats = ppo_update(&net, &mut adam, &batch(samples), config, STEP_SIZE, &mut rng, &mut || {});
    (weights(&net), stats.expect("the update takes a step"))
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The gradient of the whole PPO loss at θ over one minibatch, in f64:
/// policy − entropy_coefficient · entropy + value_loss_coefficient · MSE.
fn hand_gradient(theta: &[f64; 8], minibatch: &[Sample], config: &PpoConfig) -> [f64; 8] {
    let n = minibatch.len() as f64;
    let mut advantages: Vec<f64> = minibatch.iter().map(|s| s.advantage).collect();
    if config.normalise_advantages {
        let mean = advantages.iter().sum::<f64>() / n;
        let std = (advantages.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        advantages.iter_mut().for_each(|a| *a = (*a - mean) / (std + 1e-8));
    }
    let eps = config.clip_epsilon;
    let mut g = [0.0f64; 8];
    for (s, &a) in minibatch.iter().zip(&advantages) {
        let ratio = (log_prob(theta, s) - (log_prob(&THETA0, s) - s.ratio.ln())).exp();
        // The clipped term max(−Â r, −Â clip(r)) is constant in θ where it wins.
        let clipped = (a > 0.0 && ratio > 1.0 + eps) || (a < 0.0 && ratio < 1.0 - eps);
        if !clipped {
            // d(−Â r / n) = −(Â / n) · r · d log π.
            let d = -a / n * ratio;
            for j in 0..2 {
                let sigma = theta[4 + j].exp();
                let z = (s.action[j] - (theta[j] * s.x + theta[2 + j])) / sigma;
                g[j] += d * z / sigma * s.x;
                g[2 + j] += d * z / sigma;
                g[4 + j] += d * (z * z - 1.0);
            }
        }
        // d(coef · (V − R)² / n).
        let error = theta[6] * s.x + theta[7] - s.ret;
        g[6] += config.value_loss_coefficient * 2.0 * error * s.x / n;
        g[7] += config.value_loss_coefficient * 2.0 * error / n;
    }
    // The entropy Σ_j (s_j + ½ + ½ ln 2π), mean over samples: d/ds_j = 1.
    for j in LOG_STD {
        g[j] -= config.entropy_coefficient;
    }
    g
}

/// One epoch of one minibatch, with normalisation, an entropy bonus and
/// gradient-norm clipping that bites, against the f64 gradient clipped by
/// hand and Adam's first step θ − lr · g / (|g| + ε) (m̂ = g, v̂ = g²).
#[test]
fn one_update_matches_the_gradient_written_out_by_hand() {
    for normalise in [true, false] {
        let mut config = config(1, 6, normalise);
        config.entropy_coefficient = 0.05;
        config.clip_gradient_norm = true;
        config.max_gradient_norm = 0.5;
        let mut g = hand_gradient(&THETA0, &samples(), &config);
        let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(norm > 1.5 * config.max_gradient_norm, "the gradient-norm clip must bite: norm {norm}");
        g.iter_mut().for_each(|x| *x *= config.max_gradient_norm / (norm + 1e-6));
        let expected: Vec<f64> =
            THETA0.iter().zip(g).map(|(t, g)| t - STEP_SIZE * g / (g.abs() + LARGE_EPSILON)).collect();

        let model = model(&THETA0);
        let mut adam = Adam::new(&model.parameters(), config.adam_beta1, config.adam_beta2, LARGE_EPSILON);
        let mut epochs_seen = 0;
        let stats = ppo_update(
            &model,
            &mut adam,
            &batch(&samples()),
            &config,
            STEP_SIZE,
            &mut ChaCha8Rng::seed_from_u64(1),
            &mut || epochs_seen += 1,
        )
        .unwrap();
        let got = weights(&model);
        assert!(
            max_difference(&got, &expected) < 1e-6,
            "normalise = {normalise}:\n got      {got:?}\n expected {expected:?}"
        );
        assert_eq!((stats.minibatches, stats.skipped_minibatches, epochs_seen), (1, 0, 1));
        assert!((stats.grad_norm - norm).abs() < 1e-4 * norm, "grad norm {} vs {norm}", stats.grad_norm);
        assert!((stats.clip_fraction - 4.0 / 6.0).abs() < 1e-6, "clip fraction {}", stats.clip_fraction);
    }
}

/// The permutation of epoch 1: `ppo_update` shuffles 0..n in place with its
/// rng once per epoch (as its doc says), so a clone of the rng tells it.
fn first_permutation(n: usize, seed: u64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    order
}

/// Two minibatches of four; each minibatch's advantages get their own affine
/// map a ↦ k·a + c (k > 0). Normalised per minibatch, the update cannot see
/// it (a normalisation over the whole batch would: the maps differ); without
/// normalisation it moves the weights elsewhere.
#[test]
fn advantage_normalisation_is_per_minibatch() {
    let seed = 3;
    let mut base = samples();
    base.extend([
        Sample { x: -0.2, action: [0.1, 0.1], ratio: 1.05, advantage: 0.4, ret: 0.0 },
        Sample { x: 0.8, action: [-0.4, 0.2], ratio: 0.9, advantage: -1.2, ret: 0.7 },
    ]);
    let order = first_permutation(base.len(), seed);
    let mut mapped = base.clone();
    for (position, &i) in order.iter().enumerate() {
        let (k, c) = if position < 4 { (3.0, 5.0) } else { (0.5, -2.0) };
        mapped[i].advantage = k * base[i].advantage + c;
    }
    let on = |s: &[Sample]| update(s, &config(1, 4, true), LARGE_EPSILON, seed).0;
    let off = |s: &[Sample]| update(s, &config(1, 4, false), LARGE_EPSILON, seed).0;
    let (unchanged, changed) = (max_difference(&on(&base), &on(&mapped)), max_difference(&off(&base), &off(&mapped)));
    assert!(unchanged < 1e-6, "normalised per minibatch, the maps changed the weights by {unchanged:e}");
    assert!(changed > 1e-4, "unnormalised, the maps changed the weights by only {changed:e}");
}

/// With every advantage 0 (no policy gradient) the only force on the
/// log-std is the entropy bonus: −coef · H in the loss has gradient −coef on
/// each log-std entry, so every Adam step raises it by lr · coef / (coef + ε)
/// (a constant gradient gives m̂ = g, v̂ = g²). The mean's weights stay put.
#[test]
fn a_positive_entropy_coefficient_raises_the_log_std() {
    let flat: Vec<Sample> = samples().into_iter().map(|s| Sample { advantage: 0.0, ..s }).collect();
    let (epochs, epsilon) = (3u64, 1e-5);
    for coefficient in [0.0, 0.01] {
        let mut config = config(epochs, 3, true);
        config.entropy_coefficient = coefficient;
        let (got, stats) = update(&flat, &config, epsilon, 2);
        let steps = (epochs * 2) as f64;
        assert_eq!(stats.minibatches, epochs * 2);
        for j in LOG_STD {
            let expected = THETA0[j] + steps * STEP_SIZE * coefficient / (coefficient + epsilon);
            assert!((got[j] - expected).abs() < 1e-6, "coefficient {coefficient}: log-std {} vs {expected}", got[j]);
        }
        assert!(max_difference(&got[..4], &THETA0[..4]) < 1e-7, "the mean moved: {got:?}");
    }
}

/// Without normalisation (so one sample's advantage does not reach the
/// others), making the clipped samples' advantages five times larger leaves
/// the update exactly as it was, while doing the same to an unclipped
/// sample changes it.
#[test]
fn samples_whose_ratio_is_clipped_give_no_policy_gradient() {
    let config = config(1, 6, false);
    let run = |scaled: &[usize]| {
        let mut s = samples();
        for &i in scaled {
            s[i].advantage *= 5.0;
        }
        update(&s, &config, LARGE_EPSILON, 4).0
    };
    let base = run(&[]);
    let clipped = max_difference(&base, &run(&CLIPPED));
    assert!(clipped < 1e-7, "the clipped samples moved the weights by {clipped:e}");
    for unclipped in [2, 3] {
        let moved = max_difference(&base, &run(&[unclipped]));
        assert!(moved > 1e-4, "unclipped sample {unclipped} moved the weights by only {moved:e}");
    }
}

/// Samples 1..=3 are one sample three times, sample 0 has a NaN advantage;
/// minibatches of two. Every epoch one minibatch holds the NaN (it is
/// skipped) and the other is two copies of the finite sample, whatever the
/// shuffle: so the result must equal three epochs on those two copies alone.
#[test]
fn a_nan_advantage_skips_only_the_minibatches_holding_it() {
    let finite = samples()[2];
    let with_nan = [Sample { advantage: f64::NAN, ..samples()[4] }, finite, finite, finite];
    for normalise in [true, false] {
        let config = config(3, 2, normalise);
        let (got, stats) = update(&with_nan, &config, LARGE_EPSILON, 5);
        let (expected, alone) = update(&[finite, finite], &config, LARGE_EPSILON, 5);
        assert_eq!((stats.minibatches, stats.skipped_minibatches), (3, 3), "normalise = {normalise}");
        assert_eq!(alone.minibatches, 3);
        assert!(got.iter().all(|w| w.is_finite()), "{got:?}");
        assert!(max_difference(&got, &THETA0) > 1e-4, "the finite minibatches took no step");
        assert!(max_difference(&got, &expected) < 1e-6, "\n got      {got:?}\n expected {expected:?}");
        let averages = [stats.policy_loss, stats.value_loss, stats.entropy, stats.approx_kl, stats.grad_norm];
        assert!(averages.iter().all(|x| x.is_finite()), "{stats:?}");
        assert!((stats.value_loss - alone.value_loss).abs() < 1e-6, "averages over the steps taken: {stats:?}");
    }
}

/// Distinct samples, one NaN advantage, one epoch of three minibatches of
/// two: the weights equal those of the other two minibatches alone, in the
/// same order (the epoch's order from a twin of the rng).
#[test]
fn a_nan_in_distinct_samples_gives_the_update_of_the_other_minibatches() {
    let seed = 6;
    let mut with_nan = samples();
    with_nan[3].advantage = f64::NAN;
    let config = config(1, 2, true);
    let (got, stats) = update(&with_nan, &config, LARGE_EPSILON, seed);
    assert_eq!((stats.minibatches, stats.skipped_minibatches), (2, 1));

    let net = model(&THETA0);
    let mut adam = Adam::new(&net.parameters(), config.adam_beta1, config.adam_beta2, LARGE_EPSILON);
    let order = first_permutation(with_nan.len(), seed);
    for pair in order.chunks(2).filter(|pair| !pair.contains(&3)) {
        let alone: Vec<Sample> = pair.iter().map(|&i| with_nan[i]).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        ppo_update(&net, &mut adam, &batch(&alone), &config, STEP_SIZE, &mut rng, &mut || {}).unwrap();
    }
    assert_eq!(adam.steps, 2);
    let expected = weights(&net);
    assert!(got.iter().all(|w| w.is_finite()) && max_difference(&got, &THETA0) > 1e-4, "{got:?}");
    assert!(max_difference(&got, &expected) < 1e-6, "\n got      {got:?}\n expected {expected:?}");
}

/// A whole batch of NaN: no minibatch can step, so the update fails with an
/// error that says so and what to try, Adam takes no step and the weights
/// are as they were.
#[test]
fn an_all_nan_batch_fails_with_an_update_error_and_keeps_the_weights() {
    let nan: Vec<Sample> = samples().into_iter().map(|s| Sample { advantage: f64::NAN, ret: f64::NAN, ..s }).collect();
    let config = config(2, 4, true);
    let net = model(&THETA0);
    let mut adam = Adam::new(&net.parameters(), config.adam_beta1, config.adam_beta2, LARGE_EPSILON);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let error = ppo_update(&net, &mut adam, &batch(&nan), &config, STEP_SIZE, &mut rng, &mut || {}).unwrap_err();
    let UpdateError::AllMinibatchesSkipped { minibatches, epochs, .. } = &error;
    assert_eq!((*minibatches, *epochs), (4, 2), "{error}");
    let message = error.to_string();
    assert!(message.contains("ppo.step_size") && message.contains("non-finite"), "{message}");
    assert_eq!(adam.steps, 0);
    assert_eq!(weights(&net), weights(&model(&THETA0)));
}

/// Regression: a NaN gradient norm skipped the gradient clip (`NaN < 1` is
/// false), Adam carried the NaN into every weight, and the first symptom was
/// the panic "the learner's own weights fit its layout" when the iteration
/// published its policy. A NaN value weight (so every value, advantage and
/// return is NaN) must now end the iteration with `IterationError::Update`,
/// the policy untouched.
#[test]
fn a_non_finite_update_ends_the_iteration_with_an_error_not_a_weights_panic() {
    let config = common::report_config();
    let mut learner = Learner::new(&config);
    let mut value = learner.model.value_flat();
    value[0] = f32::NAN;
    let policy = learner.model.policy_flat();
    learner.model = ActorCritic::from_flat(
        learner.model.policy_layout.clone(),
        learner.model.value_layout.clone(),
        &policy,
        &value,
    );
    let mut source = PointReachSource::new(2, config.observation.preset.dim(), config.ppo.seed);
    source.publish_policy(&learner.snapshot()).unwrap();
    let error = learner.iterate(&mut source).unwrap_err();
    assert!(matches!(error, IterationError::Update { iteration: 1, .. }), "{error}");
    assert!(error.to_string().contains("ppo.step_size"), "{error}");
    assert_eq!(learner.model.policy_flat(), policy);
    assert_eq!(learner.adam.steps, 0);
}
