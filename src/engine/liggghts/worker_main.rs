//! `gepdem-liggghts-worker JOB.json`: runs one job on Debian's libliggghts for
//! `--engine liggghts` and streams samples and frames to the parent as JSON
//! lines. A binary of its own because libliggghts exports the same `lammps_*`
//! and `LAMMPS_NS` symbols as liblammps: it links libliggghts and no part of
//! the gepdem library, so the two never meet in one process. LIGGGHTS errors
//! exit this process; the parent reports them from the log.

#[path = "../records.rs"]
mod records;
// `wire` names the speed-up by the library's path, `crate::engine::speed_up`.
// The worker follows it step by step; the step counts are the parent's.
#[path = ".."]
mod engine {
    #[allow(dead_code)]
    pub mod speed_up;
}
mod wire;
mod worker;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, job] = args.as_slice() else {
        eprintln!("usage: gepdem-liggghts-worker JOB.json (started by `gepdem … --engine liggghts`)");
        return ExitCode::from(2);
    };
    match worker::run(std::path::Path::new(job)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e:#}");
            ExitCode::FAILURE
        }
    }
}
