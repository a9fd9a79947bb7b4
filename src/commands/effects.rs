//! `gepdem effects`: the effects library, as a table or as JSON.

use std::io::Write;

use crate::commands::Failure;
use gepdem::effects::REGISTRY;

pub fn list(json: bool) -> Result<(), Failure> {
    if json {
        let list: Vec<serde_json::Value> = REGISTRY
            .iter()
            .map(|e| serde_json::json!({ "name": e.name(), "summary": e.summary(), "parameters": [e.parameter()] }))
            .collect();
        let text = serde_json::to_string_pretty(&list).map_err(|e| Failure::Run(e.into()))?;
        // A closed pipe (`| head`) ends the listing quietly.
        let _ = writeln!(std::io::stdout().lock(), "{text}");
        return Ok(());
    }
    println!("{:<24} {:<28} {:>6} {:>9} {:>9}  what it adds", "effect", "parameter", "unit", "min", "max");
    for e in REGISTRY {
        let p = e.parameter();
        println!("{:<24} {:<28} {:>6} {:>9} {:>9}  {}", e.name(), p.name, p.unit, p.min, p.max, e.summary());
    }
    println!(
        "\nSwitch them on with --effects NAME=VALUE[,NAME=VALUE] (simulate, twin); docs/effects.md explains each."
    );
    Ok(())
}
