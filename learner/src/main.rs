//! The learner binary (the PPO learner arrives with its issue).

fn main() {
    eprintln!("learner: not built yet");
    std::process::exit(2);
}
