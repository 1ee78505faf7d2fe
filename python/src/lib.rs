//! `grasp_env._core`: grasp's task (the actor crate's rapier3d episodes)
//! for Python. The Gymnasium classes are in Python (`python/grasp_env/`);
//! this module is their engine:
//!
//! - [`env::Env`]: one environment (reset, step, frames and GIFs);
//! - [`vector::VecEnv`]: N of them stepped in Rust threads without the GIL;
//! - [`seeds`]: which episode an environment runs, as `actor eval` picks it.
//!
//! Observations and rewards are the preset's, raw: the learner's
//! normalisation stays in the learner.

mod env;
mod episode;
mod seeds;
mod vector;

use pyo3::prelude::*;

/// The module: its classes.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::Env>()?;
    m.add_class::<vector::VecEnv>()?;
    m.add_class::<env::TaskSpec>()?;
    Ok(())
}
