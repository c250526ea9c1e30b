//! One run of a design with nothing observed, for counting the march's
//! instructions under a profiler (the criterion benches time it; on a
//! shared machine a count is steadier than a time):
//!
//! ```text
//! cargo build --release -p gearbounce-core --example march_profile
//! valgrind --tool=callgrind target/release/examples/march_profile \
//!     configs/smith-helical.toml run.meshes=4000 run.phase=exact run.settle_s=4.95
//! ```
//!
//! Arguments: a config file, then any number of `section.key=value`
//! overrides.

use gearbounce_core::config::{self, Override};
use gearbounce_core::sim::{NoObserver, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: march_profile CONFIG [SECTION.KEY=VALUE ...]")?;
    let overrides = args
        .map(|s| s.parse::<Override>())
        .collect::<Result<Vec<_>, _>>()?;
    let design = config::load(std::path::Path::new(&path), &overrides)?;
    let outcome = Simulation::new(&design).run(&mut NoObserver, None)?;
    println!(
        "{} steps, peak force {:.1} N",
        outcome.summary.steps, outcome.summary.max_contact_force_n
    );
    Ok(())
}
