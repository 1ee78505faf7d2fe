use grasp_actor::env::Environment;
use grasp_protocol::config::Config;
fn main() {
    let config = Config::load(std::path::Path::new("assets/config/report.toml")).unwrap();
    let mut env = Environment::new(&config).unwrap();
    env.reset(1);
    for _ in 0..3 {
        env.step([0.0, 0.0]);
    }
    let s = env.scene();
    for pair in s.world.narrow_phase.contact_pairs_with(s.handles.cuboid_collider) {
        let other = if pair.collider1 == s.handles.cuboid_collider { pair.collider2 } else { pair.collider1 };
        let pos = s.world.colliders[other].position().translation;
        for m in pair.manifolds() {
            for p in &m.points {
                println!("other {:?} at {:?} dist {} active {}", other, pos, p.dist, pair.has_any_active_contact());
            }
        }
    }
}
