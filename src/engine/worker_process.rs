//! What the LAMMPS and LIGGGHTS engines share on the parent's side: each runs
//! its library in a worker process that streams [`WorkerMessage`]s as JSON
//! lines; the parent relays them to the observer, answers each sample with
//! `continue` or `stop`, and, when the worker fails, reads the engine's log.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::Child;

use super::interface::{Control, EngineError, Observer};
use super::records::{RunSummary, WorkerMessage};

/// The world size when this very process was started by `mpirun -np N`
/// (N > 1): LAMMPS then runs in it directly, and LIGGGHTS refuses.
pub fn launched_by_mpirun() -> Option<u32> {
    let size: u32 = std::env::var("OMPI_COMM_WORLD_SIZE").ok()?.parse().ok()?;
    (size > 1).then_some(size)
}

/// Relays `child`'s messages to `observer` until the worker ends, and returns
/// its summary. A failed worker is reported with the first ERROR line of
/// `log` (else its stderr, else its exit status) and the folder holding the
/// input and log; an ERROR naming a numerical instability comes back as
/// [`EngineError::Unstable`]. A bad message or an observer error kills the
/// worker, so that no orphan keeps running.
pub fn relay(
    engine: &str,
    mut child: Child,
    observer: &mut dyn Observer,
    log: &Path,
) -> Result<RunSummary, EngineError> {
    let failed = |message: String| EngineError::Failed { engine: engine.into(), message };
    let mut to_worker = child.stdin.take().expect("piped stdin");
    let from_worker = BufReader::new(child.stdout.take().expect("piped stdout"));
    let mut summary = None;
    let mut abort = None;
    for line in from_worker.lines() {
        let Ok(line) = line else { break };
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<WorkerMessage>(&line) {
            Err(e) => {
                abort = Some(failed(format!("unreadable worker message ({e}): {line}")));
                break;
            }
            Ok(WorkerMessage::Sample(s)) => {
                let reply = match observer.sample(&s) {
                    Control::Continue => "continue\n",
                    Control::Stop => "stop\n",
                };
                // A worker that already quit is reported below, from its exit status.
                let _ = to_worker.write_all(reply.as_bytes()).and_then(|_| to_worker.flush());
            }
            Ok(WorkerMessage::Frame(f)) => {
                if let Err(e) = observer.frame(&f) {
                    abort = Some(EngineError::Observer(e));
                    break;
                }
            }
            Ok(WorkerMessage::Done(s)) => summary = Some(s),
        }
    }
    drop(to_worker);
    if let Some(e) = abort {
        let _ = child.kill();
        let _ = child.wait();
        return Err(e);
    }
    let output = child.wait_with_output().map_err(|e| failed(e.to_string()))?;
    match summary {
        Some(s) if output.status.success() => Ok(s),
        _ => {
            let stderr = String::from_utf8_lossy(&output.stderr).trim().to_string();
            let reason = first_error(log)
                .or_else(|| (!stderr.is_empty()).then_some(stderr))
                .unwrap_or_else(|| format!("the worker exited with {}", output.status));
            let folder = log.parent().unwrap_or(log);
            let message = format!("{reason} (input and log in {})", folder.display());
            if reason.contains("numerical instability") {
                Err(EngineError::Unstable { engine: engine.into(), message })
            } else {
                Err(failed(message))
            }
        }
    }
}

/// The engine's first ERROR line, and the line after it when that is clean
/// text, from its log.
///
/// The log is read lossily: LIGGGHTS 3.8 sometimes writes uninitialised bytes
/// after its ERROR line, which would make a strict UTF-8 read lose the whole
/// message.
fn first_error(log: &Path) -> Option<String> {
    let bytes = std::fs::read(log).ok()?;
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().collect();
    let k = lines.iter().position(|l| l.trim_start().starts_with("ERROR"))?;
    let mut message = lines[k].trim().to_string();
    if let Some(next) = lines.get(k + 1) {
        let clean =
            !next.trim().is_empty() && !next.chars().any(|c| c == char::REPLACEMENT_CHARACTER || c.is_control());
        if clean {
            message.push(' ');
            message.push_str(next.trim());
        }
    }
    Some(message)
}

/// A session directory of its own for an Open MPI process about to start:
/// Open MPI singletons started at the same moment race to create the shared
/// one (/tmp/ompi.HOST.UID) and one of them fails with "mkdir ... File
/// exists" (seen with parallel diagnosis runs on LAMMPS). Short, under the
/// temporary folder, since Open MPI puts Unix sockets in it. Removed when the
/// returned guard drops.
pub struct MpiSessionDir(pub std::path::PathBuf);

impl MpiSessionDir {
    pub fn new() -> std::io::Result<MpiSessionDir> {
        static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("gepdem-mpi-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        Ok(MpiSessionDir(dir))
    }

    /// Points `command`'s Open MPI at this directory.
    pub fn apply(&self, command: &mut std::process::Command) {
        command.env("OMPI_MCA_orte_tmpdir_base", &self.0);
    }
}

impl Drop for MpiSessionDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_survives_garbage_bytes_after_it() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log");
        let mut bytes = b"neighbor -1 nsq\nERROR: Illegal neighbor command (./src/neighbor.cpp:1865)\n N".to_vec();
        bytes.extend_from_slice(&[0xff, 0x6f, 0xfe, b'\n']);
        std::fs::write(&log, bytes).unwrap();
        assert_eq!(first_error(&log).unwrap(), "ERROR: Illegal neighbor command (./src/neighbor.cpp:1865)");
    }

    #[test]
    fn a_clean_second_line_is_kept_and_no_error_gives_none() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log");
        std::fs::write(&log, "run 10\nERROR: Lost atoms: original 2 current 1\nLast command: run 10\n").unwrap();
        assert_eq!(first_error(&log).unwrap(), "ERROR: Lost atoms: original 2 current 1 Last command: run 10");
        std::fs::write(&log, "run 10\nLoop time of 0.1\n").unwrap();
        assert_eq!(first_error(&log), None);
    }
}
