//! Command-line replacements for config values (`learner train --iterations`,
//! `--seed`, `--target-success-rate`, and any key by `--set KEY=VALUE`),
//! checked by the same rules as the file.
//!
//! A run records the overrides it was started with (`learner train` writes
//! them into its run directory), so `--resume` and `verify-run` apply them
//! again without the flags being repeated.

use serde::{Deserialize, Serialize};

use super::error::InvalidValue;
use super::validate::Validate;
use super::Config;

/// Values given on a command line in place of the config file's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// `--iterations N`: replaces `ppo.total_iterations`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_iterations: Option<u64>,
    /// `--seed N`: replaces `ppo.seed` and `training.actor_seed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// `--target-success-rate R`: replaces `training.target_success_rate`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_success_rate: Option<f64>,
    /// `--solver-iterations N`: replaces `physics.solver_iterations` (to
    /// check that outcomes do not hang on the solver's convergence).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver_iterations: Option<u32>,
    /// `--arm MODEL`: replaces `physics.arm` (the same episodes on the other
    /// arm model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<super::ArmModel>,
    /// `--set KEY=VALUE` (repeatable): replaces the value at the dotted
    /// `KEY` (one that the config has, as `learner config get` names it)
    /// by the TOML `VALUE` (`transport.max_actors=128`,
    /// `ppo.off_policy_correction="vtrace"`), applied in order after the
    /// flags above. What `deploy/bench.sh`'s scale lines use to size a
    /// preset for many actors without a copy of its file.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<String>,
}

/// An override gives a value the config's rules refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{flag} {value}: {error}")]
pub struct OverrideError {
    /// The command-line flag (`--iterations`).
    pub flag: &'static str,
    /// The value given, as written.
    pub value: String,
    /// What the config's rules say about it.
    pub error: InvalidValue,
}

impl Overrides {
    /// True when nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// These overrides with every value `later` sets taking precedence.
    pub fn then(&self, later: &Overrides) -> Overrides {
        Overrides {
            total_iterations: later.total_iterations.or(self.total_iterations),
            seed: later.seed.or(self.seed),
            target_success_rate: later.target_success_rate.or(self.target_success_rate),
            solver_iterations: later.solver_iterations.or(self.solver_iterations),
            arm: later.arm.or(self.arm),
            // Every setting, the later ones last (so they win).
            set: self.set.iter().chain(&later.set).cloned().collect(),
        }
    }
}

impl Config {
    /// This config with `overrides` applied, validated again as a whole by
    /// the loader's rules; an invalid result names the flag that made it so.
    pub fn with_overrides(&self, overrides: &Overrides) -> Result<Config, OverrideError> {
        let mut config = self.clone();
        let check = |flag: &'static str, value: String, config: &Config| {
            config.validate("").map_err(|error| OverrideError { flag, value, error })
        };
        if let Some(n) = overrides.total_iterations {
            config.ppo.total_iterations = n;
            check("--iterations", n.to_string(), &config)?;
        }
        if let Some(seed) = overrides.seed {
            config.ppo.seed = seed;
            config.training.actor_seed = seed;
            check("--seed", seed.to_string(), &config)?;
        }
        if let Some(rate) = overrides.target_success_rate {
            config.training.target_success_rate = rate;
            check("--target-success-rate", rate.to_string(), &config)?;
        }
        if let Some(n) = overrides.solver_iterations {
            config.physics.solver_iterations = n;
            check("--solver-iterations", n.to_string(), &config)?;
        }
        if let Some(arm) = overrides.arm {
            config.physics.arm = arm;
            check("--arm", arm.name().to_owned(), &config)?;
        }
        for setting in &overrides.set {
            config = config.with_setting(setting)?;
        }
        Ok(config)
    }

    /// This config with one `--set KEY=VALUE` applied: the value at the
    /// dotted key replaced by the TOML value, then read and validated again
    /// as a whole by the loader's rules.
    fn with_setting(&self, setting: &str) -> Result<Config, OverrideError> {
        let refuse = |key: &str, value: &str, message: String| OverrideError {
            flag: "--set",
            value: setting.to_owned(),
            error: InvalidValue { key: key.to_owned(), value: value.to_owned(), message },
        };
        let Some((key, value)) = setting.split_once('=') else {
            return Err(refuse(setting, "", "expected KEY=VALUE, e.g. transport.max_actors=128".into()));
        };
        let (key, value) = (key.trim(), value.trim());
        let parsed: toml::Table = toml::from_str(&format!("v = {value}")).map_err(|e| {
            refuse(key, value, format!("not a TOML value ({}); strings need quotes: KEY='\"text\"'", first_line(&e)))
        })?;
        let new = parsed.into_iter().next().map(|(_, v)| v).expect("one key was parsed");
        let mut whole = toml::Value::try_from(self).expect("a config is representable in TOML");
        let mut slot = &mut whole;
        for part in key.split('.') {
            let next = match slot {
                toml::Value::Table(table) => table.get_mut(part),
                _ => None,
            };
            slot = next.ok_or_else(|| {
                refuse(key, value, "the config has no such key (`learner config get KEY` reads one)".into())
            })?;
        }
        if matches!(slot, toml::Value::Table(_)) {
            return Err(refuse(key, value, "names a whole table; set one of its keys".into()));
        }
        *slot = new;
        let text = toml::to_string(&whole).expect("a TOML value prints");
        Config::from_toml_str(&text, std::path::Path::new("--set")).map_err(|e| match e {
            super::ConfigLoadError::Invalid { error, .. } => {
                OverrideError { flag: "--set", value: setting.to_owned(), error }
            }
            other => refuse(key, value, other.to_string()),
        })
    }
}

/// The first line of a parser's message.
fn first_line(e: &impl std::fmt::Display) -> String {
    e.to_string().lines().next().unwrap_or_default().to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> Config {
        Config::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/report.toml")).unwrap()
    }

    #[test]
    fn overrides_are_checked_by_the_configs_own_rules_and_name_their_flag() {
        let config = report();
        let ok = config
            .with_overrides(&Overrides {
                total_iterations: Some(5),
                seed: Some(3),
                target_success_rate: Some(2.0),
                solver_iterations: Some(8),
                arm: Some(crate::config::ArmModel::Velocity),
                set: vec![],
            })
            .unwrap();
        assert_eq!((ok.ppo.total_iterations, ok.ppo.seed, ok.training.actor_seed), (5, 3, 3));
        assert_eq!(ok.physics.solver_iterations, 8);
        assert_eq!(ok.physics.arm, crate::config::ArmModel::Velocity);
        let err = config.with_overrides(&Overrides { solver_iterations: Some(0), ..Overrides::default() }).unwrap_err();
        assert_eq!(err.flag, "--solver-iterations");
        assert!(err.to_string().contains("physics.solver_iterations"), "{err}");
        let err = config.with_overrides(&Overrides { total_iterations: Some(0), ..Overrides::default() }).unwrap_err();
        assert_eq!(err.flag, "--iterations");
        assert!(err.to_string().contains("ppo.total_iterations"), "{err}");
        let err =
            config.with_overrides(&Overrides { target_success_rate: Some(-0.5), ..Overrides::default() }).unwrap_err();
        assert_eq!(err.flag, "--target-success-rate");
        assert!(
            err.to_string().contains("training.target_success_rate") && err.to_string().contains("[0, 2]"),
            "{err}"
        );
    }

    #[test]
    fn later_overrides_take_precedence() {
        let first = Overrides { total_iterations: Some(5), seed: Some(3), ..Overrides::default() };
        let later = Overrides { total_iterations: Some(9), ..Overrides::default() };
        assert_eq!(first.then(&later), Overrides { total_iterations: Some(9), seed: Some(3), ..Overrides::default() });
        assert!(Overrides::default().is_empty());
    }

    #[test]
    fn a_setting_replaces_any_key_and_is_checked_by_the_configs_rules() {
        let config = report();
        let set = |s: &[&str]| Overrides { set: s.iter().map(|s| s.to_string()).collect(), ..Overrides::default() };
        let ok = config
            .with_overrides(&set(&["transport.max_actors=128", "ppo.off_policy_correction = \"vtrace\""]))
            .unwrap();
        assert_eq!(ok.transport.max_actors, 128);
        assert_eq!(ok.get("ppo.off_policy_correction"), Some(toml::Value::String("vtrace".into())));
        // Everything else is the file's.
        assert_eq!(ok.ppo.samples_per_iteration, config.ppo.samples_per_iteration);
        assert_eq!(ok.scene.robot_urdf, config.scene.robot_urdf);
        // The value the rules refuse names its key and the range.
        let err = config.with_overrides(&set(&["transport.max_actors=300"])).unwrap_err();
        assert_eq!(err.flag, "--set");
        assert!(err.to_string().contains("transport.max_actors") && err.to_string().contains("256"), "{err}");
        // A key the config lacks, a table, no '=' and a bad TOML value are each refused for that cause.
        let err = config.with_overrides(&set(&["transport.max_actor=3"])).unwrap_err();
        assert!(err.to_string().contains("no such key"), "{err}");
        let err = config.with_overrides(&set(&["transport=3"])).unwrap_err();
        assert!(err.to_string().contains("whole table"), "{err}");
        let err = config.with_overrides(&set(&["transport.max_actors"])).unwrap_err();
        assert!(err.to_string().contains("KEY=VALUE"), "{err}");
        let err = config.with_overrides(&set(&["ppo.off_policy_correction=vtrace"])).unwrap_err();
        assert!(err.to_string().contains("not a TOML value"), "{err}");
        // Later settings win, also across `then`.
        let both = set(&["transport.max_actors=16"]).then(&set(&["transport.max_actors=32"]));
        assert_eq!(config.with_overrides(&both).unwrap().transport.max_actors, 32);
    }
}
