//! Shared by the learner's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use grasp_protocol::config::Config;

/// `assets/config/report.toml`, loaded.
pub fn report_config() -> Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml");
    Config::load(&path).expect("report.toml loads")
}
