//! The fixed scene stays bit for bit: a preset without `[randomisation]`
//! (report.toml, fast.toml) must give exactly the episodes it gave before
//! per-episode draws existed. Every step's observation, reward, flags,
//! joint angles and cuboid pose of scripted, random and learned episodes are
//! hashed (their exact bits) and compared with pins: a change detector.
//! The pins were first taken before randomisation was added and re-taken
//! on purpose since (fast.toml's twice, each time its physics changed, the
//! reason in the commit); a refactor never moves them, a physics change
//! does and says so.

mod common;

use grasp_actor::env::Environment;
use grasp_actor::policy::{LearnedPolicy, Policy, RandomPolicy, ScriptedPolicy};
use grasp_protocol::config::Config;
use grasp_protocol::hash::Fnv1a64;
use grasp_protocol::seeds::SeedSet;

/// FNV-1a (the protocol's own) over the bits of everything a step shows.
struct Bits(Fnv1a64);

impl Bits {
    fn feed(&mut self, bytes: &[u8]) {
        self.0.write(bytes);
    }
    fn f64s(&mut self, values: &[f64]) {
        for v in values {
            self.feed(&v.to_bits().to_le_bytes());
        }
    }
}

/// The hash of `episodes` episodes of `policy` in `config`'s scene.
fn episodes_hash(config: &Config, policy: &mut dyn Policy, episodes: u64) -> u64 {
    let mut env = Environment::new(config).unwrap();
    let seeds = SeedSet::study(2024);
    let mut h = Bits(Fnv1a64::new());
    for i in 0..episodes {
        let seed = seeds.episode_seed(i);
        let first: Vec<u8> = env.reset(seed).iter().flat_map(|o| o.to_bits().to_le_bytes()).collect();
        h.feed(&first);
        policy.reset(seed);
        loop {
            let out = env.step(policy.act(env.observation()));
            let obs: Vec<u8> = env.observation().iter().flat_map(|o| o.to_bits().to_le_bytes()).collect();
            h.feed(&obs);
            h.f64s(&[out.reward]);
            h.feed(&[u8::from(out.terminal), u8::from(out.truncated)]);
            h.f64s(&env.scene().joint_angles());
            let c = env.scene().cuboid().pose;
            h.f64s(&[c.translation.x, c.translation.y, c.translation.z]);
            h.f64s(&[c.rotation.i, c.rotation.j, c.rotation.k, c.rotation.w]);
            if out.end.is_some() {
                break;
            }
        }
    }
    h.0.finish()
}

fn hashes(config: &Config) -> [u64; 3] {
    let (v, w) = (config.control.max_tool_speed_y_m_s, config.control.max_angular_speed_rad_s);
    let scripted =
        episodes_hash(config, &mut ScriptedPolicy::new(&config.scripted, config.physics.control_period_s), 3);
    let random = episodes_hash(config, &mut RandomPolicy::new(v, w), 3);
    let learned = if config.observation.preset.dim() == 16 {
        let path = common::repo().join("assets/policies/fast.safetensors");
        episodes_hash(config, &mut LearnedPolicy::load(&path, config).unwrap(), 3)
    } else {
        0
    };
    [scripted, random, learned]
}

#[test]
fn a_preset_without_randomisation_is_the_fixed_scene_bit_for_bit() {
    let pins = [
        ("report.toml", common::report_config(), [0xd598_59cb_2949_5cf3, 0xc924_e250_6f74_02ad, 0]),
        // The learned hash moved once on purpose: a policy file's normaliser
        // statistics now act at the f32 precision the training actors had.
        ("fast.toml", common::fast_config(), [0x1d74_0712_9bad_810c, 0x24c4_2ebf_2cc3_ee03, 0x8203_009b_43dd_ac05]),
    ];
    for (name, config, pinned) in pins {
        let now = hashes(&config);
        assert_eq!(
            now, pinned,
            "{name}: the scene's episodes changed (hashes {now:#x?}, pinned {pinned:#x?}); a preset without \
             [randomisation] must stay the fixed scene bit for bit"
        );
    }
}
