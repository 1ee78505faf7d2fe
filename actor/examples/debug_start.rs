use grasp_actor::env::Environment;
use grasp_actor::policy::{Policy, ScriptedPolicy};
use grasp_protocol::config::Config;
fn main() {
    grasp_protocol::logging::init(Default::default());
    let path = std::env::args().nth(1).unwrap_or("assets/config/report.toml".into());
    let config = Config::load(std::path::Path::new(&path)).unwrap();
    let mut env = Environment::new(&config).unwrap();
    let mut p = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
    for ep in 0..3u64 {
        env.reset(ep);
        p.reset(ep);
        let mut ret = 0.0;
        loop {
            let a = p.act(env.observation());
            let o = env.step(a);
            ret += o.reward;
            let s = o.info.status;
            if env.steps() % 4 == 0 || o.end.is_some() {
                let c = env.scene().cuboid().pose.translation;
                println!(
                    "t {:.2} ang {:6.1} tilt {:5.1} cz {:.3} cy {:.3} on {} desk {} still {} d {:.3} r {:.1} {:?}",
                    env.time_s(),
                    env.ee_angle_rad().to_degrees(),
                    s.tilt_from_horizontal_deg,
                    c.z,
                    c.y,
                    s.on_end_effector as u8,
                    s.touching_desk as u8,
                    s.still_relative_to_end_effector as u8,
                    s.distance_to_tool_point_m,
                    o.reward,
                    o.end
                );
            }
            if o.end.is_some() {
                break;
            }
        }
        println!("episode {ep} return {ret}");
    }
}
