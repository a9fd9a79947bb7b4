//! The narrow interface between virtual experiments and simulators: an engine
//! runs a [`Scene`] under a [`Protocol`] and reports to an [`Observer`].
//! Calibration and diagnosis only ever see this module.

mod interface;
#[cfg(feature = "lammps")]
pub mod lammps;
#[cfg(feature = "liggghts")]
pub mod liggghts;
pub mod native;
mod records;
pub mod speed_up;
#[cfg(any(feature = "lammps", feature = "liggghts"))]
mod worker_process;

pub use interface::{
    BondView, Control, Engine, EngineError, EngineOptions, GroupMotion, InitialStretch, Observer, Protocol, SpeedUp,
};
pub use records::{BondCounts, Frame, RunSummary, Sample, TimeByStage, WorkerMessage};

type Factory = fn(&EngineOptions) -> anyhow::Result<Box<dyn Engine>>;

/// Engines by name, as `--engine NAME` selects them. A new engine is one file plus one line here.
fn registry() -> Vec<(&'static str, Factory)> {
    #[allow(unused_mut)]
    let mut engines: Vec<(&'static str, Factory)> = vec![("native", native::create)];
    #[cfg(feature = "lammps")]
    engines.push(("lammps", lammps::create));
    #[cfg(feature = "liggghts")]
    engines.push(("liggghts", liggghts::create));
    engines
}

/// Engines that exist in the design but need a feature build, with the hint to give.
const NOT_BUILT: &[(&str, &str)] = &[
    (
        "lammps",
        "the LAMMPS engine is not in this build. Install Debian's LAMMPS (`apt-get install liblammps-dev lammps \
         libclang-dev libfmt-dev openmpi-bin libopenmpi-dev`) and build with `cargo build --release --features lammps`",
    ),
    (
        "liggghts",
        "the LIGGGHTS engine is not in this build. Install Debian's LIGGGHTS (`apt-get install liggghts \
         libliggghts-dev`) and build with `cargo build --release --features liggghts`",
    ),
];

pub fn names() -> Vec<&'static str> {
    registry().iter().map(|(n, _)| *n).collect()
}

pub fn create(name: &str, options: &EngineOptions) -> anyhow::Result<Box<dyn Engine>> {
    if let Some((_, factory)) = registry().into_iter().find(|(n, _)| *n == name) {
        return factory(options);
    }
    if let Some((_, hint)) = NOT_BUILT.iter().find(|(n, _)| *n == name) {
        anyhow::bail!("--engine {name}: {hint}");
    }
    anyhow::bail!("--engine {name}: unknown engine; available: {}", names().join(", "))
}
