//! `gepdem params`: the parameters that a file and overrides resolve to, as TOML.

use std::path::Path;

use gepdem::config;

use crate::commands::Failure;

pub fn run(params: Option<&Path>, set: &[String]) -> Result<(), Failure> {
    config::load(params, set).map_err(|e| Failure::Input(e.into())).and_then(|l| {
        print!("{}", toml::to_string(&l.parameters).map_err(|e| Failure::Run(e.into()))?);
        Ok(())
    })
}
