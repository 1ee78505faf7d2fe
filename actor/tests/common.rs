//! Shared by the actor's tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use grasp_protocol::config::Config;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_owned()
}

/// `assets/config/report.toml`, loaded.
pub fn report_config() -> Config {
    Config::load(&repo().join("assets/config/report.toml")).expect("report.toml loads")
}
