//! One concept: a whole episode of the scripted policy, printed as a
//! timeline (collar angle, cuboid tilt and height, contacts, reward).
//!
//! `cargo run --release -p grasp-actor --example scripted_episode [CONFIG] [SEED]`

use grasp_actor::env::Environment;
use grasp_actor::policy::{Policy, ScriptedPolicy};
use grasp_protocol::config::Config;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| "assets/config/report.toml".into());
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    let config = Config::load(std::path::Path::new(&path))?;
    let mut env = Environment::new(&config)?;
    let mut policy = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    env.reset(seed);
    policy.reset(seed);
    let mut episode_return = 0.0;
    println!(" time_s  collar_deg  tilt_deg  cuboid_z_m  on_ee  on_desk  reward");
    loop {
        let out = env.step(policy.act(env.observation()));
        episode_return += out.reward;
        let s = out.info.status;
        if env.steps() % 4 == 0 || out.end.is_some() {
            println!(
                "{:7.2} {:11.1} {:9.1} {:11.3} {:6} {:8} {:7.1}",
                env.time_s(),
                env.ee_angle_rad().to_degrees(),
                s.tilt_from_horizontal_deg,
                s.centre_height_m,
                s.on_end_effector,
                s.touching_desk,
                out.reward
            );
        }
        if let Some(end) = out.end {
            println!("ended: {end:?}, return {episode_return:.1}");
            return Ok(());
        }
    }
}
