//! Gives the learner's binary, tests and benches an rpath to libtorch's
//! `lib/` folder, so they run without `LD_LIBRARY_PATH`.
//!
//! torch-sys (`links = "tch"`) publishes the folder it linked against as
//! `DEP_TCH_LIBTORCH_LIB`; cargo shows it only to crates that depend on
//! torch-sys directly, which is why `torch-sys` is in `[dependencies]`.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var_os("DEP_TCH_LIBTORCH_LIB") {
        Some(lib) => println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.to_string_lossy()),
        None => println!(
            "cargo:warning=torch-sys did not say where libtorch is (DEP_TCH_LIBTORCH_LIB unset): \
             the learner will need LD_LIBRARY_PATH to start"
        ),
    }
}
