use grasp_actor::env::Environment;
use grasp_actor::policy::{Policy, ScriptedPolicy};
use grasp_protocol::config::Config;
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap_or("assets/config/report.toml".into());
    let mut config = Config::load(std::path::Path::new(&path)).unwrap();
    for iters in [4u32, 2, 1] {
        config.physics.solver_iterations = iters;
        let mut env = Environment::new(&config).unwrap();
        let mut p = ScriptedPolicy::new(&config.scripted, config.physics.control_period_s);
        let t = Instant::now();
        let mut n = 0;
        let mut succ = 0;
        for ep in 0..20u64 {
            env.reset(ep);
            p.reset(ep);
            loop {
                let o = env.step(p.act(env.observation()));
                n += 1;
                if let Some(e) = o.end {
                    if o.terminal && o.reward > 500.0 {
                        succ += 1;
                    }
                    let _ = e;
                    break;
                }
            }
        }
        let dt = t.elapsed().as_secs_f64();
        // physics only
        env.reset(0);
        p.reset(0);
        for _ in 0..25 {
            env.step(p.act(env.observation()));
        }
        let t2 = Instant::now();
        for _ in 0..2000 {
            env.scene_mut().step();
        }
        let ps = t2.elapsed().as_secs_f64() / 2000.0 * 1e6;
        println!(
            "iters {iters}: {:.0} steps/s, {:.0} us/step, physics {:.1} us, success {succ}/20",
            n as f64 / dt,
            dt / n as f64 * 1e6,
            ps
        );
    }
}
