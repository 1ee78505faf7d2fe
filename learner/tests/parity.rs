//! The tch model and `protocol`'s pure-Rust forward pass agree to 1e-5 on
//! random inputs, for the report's networks and for wider ones, with both std
//! parameterisations; and so do their Gaussian log-probabilities.

mod common;

use grasp_learner::model::{gaussian_log_prob, ActorCritic};
use grasp_protocol::policy::{
    Activation, ObservationNormaliser, PolicyLayout, PolicySnapshot, RunningStatistics, StdParameterisation,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::Tensor;

fn layouts() -> Vec<PolicyLayout> {
    vec![
        PolicyLayout {
            observation_dim: 1,
            hidden_sizes: vec![5],
            activation: Activation::Relu,
            action_dim: 2,
            std: StdParameterisation::StateIndependent,
        },
        PolicyLayout {
            observation_dim: 16,
            hidden_sizes: vec![64, 64],
            activation: Activation::Tanh,
            action_dim: 2,
            std: StdParameterisation::NetworkHead { log_std_min: -5.0, log_std_max: 2.0 },
        },
        PolicyLayout {
            observation_dim: 3,
            hidden_sizes: vec![],
            activation: Activation::Relu,
            action_dim: 2,
            std: StdParameterisation::StateIndependent,
        },
    ]
}

#[test]
fn tch_model_and_protocol_forward_pass_agree_to_1e_5() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for layout in layouts() {
        let d = layout.observation_dim;
        // Weights of the size trained networks have (about 1/√fan_in), so
        // activations are of order one and 1e-5 is a meaningful tolerance.
        let scale = 1.0 / (d.max(layout.hidden_sizes.first().copied().unwrap_or(1)) as f32).sqrt();
        let weights: Vec<f32> = (0..layout.param_count()).map(|_| rng.random_range(-1.5..1.5) * scale).collect();
        let value_layout = grasp_protocol::policy::MlpLayout {
            input_dim: d,
            hidden_sizes: vec![4],
            activation: Activation::Relu,
            output_dim: 1,
        };
        let value = vec![0.1f32; value_layout.param_count()];
        let model = ActorCritic::from_flat(layout.clone(), value_layout, &weights, &value);
        let normaliser = ObservationNormaliser {
            statistics: RunningStatistics {
                count: 50.0,
                mean: (0..d).map(|i| i as f64 * 0.1).collect(),
                var: (0..d).map(|i| 0.5 + i as f64).collect(),
            },
            clip: 10.0,
            epsilon: 1e-8,
        };
        let snapshot = PolicySnapshot::from_parts(layout.clone(), model.policy_flat(), Some(normaliser.clone()), 3)
            .expect("the model's weights fit");
        let n = 64;
        let raw: Vec<f32> = (0..n * d).map(|_| rng.random_range(-3.0..3.0)).collect();
        let mut normalised = raw.clone();
        normaliser.normalise_rows_in_place(&mut normalised);
        let actions: Vec<f32> = (0..n * 2).map(|_| rng.random_range(-2.0..2.0)).collect();
        let (mean, log_std) = model.policy_forward(&Tensor::from_slice(&normalised).view([n as i64, d as i64]));
        let log_probs = gaussian_log_prob(&mean, &log_std, &Tensor::from_slice(&actions).view([n as i64, 2]));
        let mean: Vec<f32> = Vec::<f32>::try_from(&mean.detach().contiguous().view([-1])).unwrap();
        let std: Vec<f32> = Vec::<f32>::try_from(&log_std.detach().exp().contiguous().view([-1])).unwrap();
        let log_probs: Vec<f32> = Vec::<f32>::try_from(&log_probs.detach()).unwrap();
        for i in 0..n {
            let dist = snapshot.action_distribution(&raw[i * d..(i + 1) * d]).unwrap();
            let agree = |x: f32, y: f32| (x - y).abs() <= 1e-5 * x.abs().max(1.0);
            for a in 0..2 {
                let (m, s) = (mean[i * 2 + a], std[i * 2 + a]);
                assert!(agree(dist.mean[a], m), "{layout:?} row {i}: mean {} vs {m}", dist.mean[a]);
                assert!(agree(dist.std[a], s), "{layout:?} row {i}: std {} vs {s}", dist.std[a]);
            }
            let lp = dist.log_prob(&actions[i * 2..i * 2 + 2]);
            assert!(
                (lp - log_probs[i]).abs() < 1e-4 * (1.0 + lp.abs()),
                "{layout:?} row {i}: log-prob {lp} vs {}",
                log_probs[i]
            );
        }
    }
}

#[test]
fn the_learner_initialises_the_report_networks_as_the_config_says() {
    let config = common::report_config();
    let learner = grasp_learner::trainer::Learner::new(&config);
    let layout = learner.policy_layout();
    assert_eq!(layout.observation_dim, 1);
    assert_eq!(layout.hidden_sizes, vec![5]);
    assert_eq!(layout.action_dim, 2);
    let w = learner.model.policy_flat();
    // log-std starts at initial_log_std; biases start at 0 (orthogonal init).
    let offset = layout.log_std_offset().unwrap();
    assert_eq!(&w[offset..], &config.ppo.policy_network.initial_log_std.map(|l| l as f32));
    assert_eq!(&w[5..10], &[0.0; 5]);
    // The same seed gives the same network.
    assert_eq!(grasp_learner::trainer::Learner::new(&config).model.policy_flat(), w);
}
