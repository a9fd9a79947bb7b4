//! The subcommands, one file each: `main.rs` only parses and dispatches.
//! Each reads its inputs, calls the library, and writes its outputs: the
//! library never touches files on their behalf.

pub mod calibrate;
pub mod campaign;
pub mod crosscheck;
pub mod diagnose;
pub mod effects;
pub mod experiments;
pub mod failure;
pub mod params;
pub mod regress;
pub mod reproduce;
pub mod sensitivity;
pub mod simulate;
pub mod study;
pub mod twin;

pub use failure::Failure;

/// `--params FILE` and `--set KEY=VALUE`, as every command that builds a parameter set takes them.
#[derive(clap::Args)]
pub struct ParameterArgs {
    /// Parameter file (TOML) overlaid on the built-in Teroson MS 9399 defaults (Table 4 with Table 1).
    #[arg(long)]
    pub params: Option<std::path::PathBuf>,
    /// Override one parameter, e.g. --set sb_emod_mpa=2.0 or --set joint.adhesive_thickness_mm=0.3.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// A comma-separated list of packing seeds, e.g. `1,2,3`; `flag` names the option in the error.
pub fn parse_seeds(flag: &str, text: &str) -> Result<Vec<u64>, Failure> {
    text.split(',')
        .map(|v| v.trim().parse::<u64>())
        .collect::<Result<Vec<_>, _>>()
        .ok()
        .filter(|v| !v.is_empty())
        .ok_or_else(|| Failure::Input(anyhow::anyhow!("{flag} {text}: expected seeds like 1,2,3")))
}
