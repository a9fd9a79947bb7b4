//! Runs kept on disk. A run is one virtual test on one engine, with given
//! parameters, unmodelled effects and packing seed, made by one build of
//! gepdem; its [`RunKey`] says all of that. A [`RunStore`] keeps what each
//! run gave under its key, so a command that is interrupted resumes without
//! redoing finished runs, and a run whose key changed in any part (another
//! parameter, effect, seed, engine or build) is done again, never reused.
//!
//! `diagnose`, `study`, `campaign`, `twin` and `calibrate --verify` keep
//! their runs here; `reproduce` drives those commands and names its stages
//! by the same [`fingerprint`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::config::Parameters;
use crate::effects::EffectSet;
use crate::output;

/// Everything a run's result depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunKey {
    pub test: String,
    pub engine: String,
    /// Every parameter, resolved.
    pub parameters: serde_json::Value,
    /// The effects switched on with their values and revisions ("none" for the base model).
    pub effects: String,
    pub seed: u64,
    /// The build that made the run: another build's runs are redone.
    pub code_revision: String,
}

impl RunKey {
    pub fn new(test: &str, engine: &str, parameters: &Parameters, effects: &EffectSet, seed: u64) -> RunKey {
        RunKey {
            test: test.into(),
            engine: engine.into(),
            parameters: serde_json::to_value(parameters).expect("parameters serialise to JSON"),
            effects: effects.cache_key(),
            seed,
            code_revision: crate::code_revision::code_revision().to_string(),
        }
    }

    /// A short stable name for the key, for file names.
    pub fn fingerprint(&self) -> String {
        fingerprint(&serde_json::to_string(self).expect("a run key serialises"))
    }
}

/// FNV-1a over the text, as 16 hex digits: stable across runs and platforms.
pub fn fingerprint(text: &str) -> String {
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3));
    format!("{hash:016x}")
}

/// What a store holds for one run.
#[derive(Serialize, Deserialize)]
struct Record<T> {
    key: RunKey,
    /// How long the run took when it was made, in seconds.
    wall_s: f64,
    value: T,
}

/// A run's value, and whether it was made now or read back.
#[derive(Debug)]
pub struct Kept<T> {
    pub value: T,
    /// The wall time of the run when it was made (s).
    pub wall_s: f64,
    /// True when the run was made by this call.
    pub fresh: bool,
}

/// A folder of runs, one JSON file each, named `LABEL_FINGERPRINT.json`.
/// The label tells a reader which run it is; the key inside is what counts.
pub struct RunStore {
    dir: PathBuf,
}

impl RunStore {
    pub fn open(dir: &Path) -> anyhow::Result<RunStore> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the run store {}", dir.display()))?;
        Ok(RunStore { dir: dir.to_path_buf() })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn file(&self, label: &str, key: &RunKey) -> PathBuf {
        self.dir.join(format!("{label}_{}.json", key.fingerprint()))
    }

    /// The kept value of `key`, if a run of exactly that key finished. A file
    /// that is damaged, or holds another key under the same name, is not a
    /// finished run.
    pub fn get<T: DeserializeOwned>(&self, label: &str, key: &RunKey) -> Option<Kept<T>> {
        let text = std::fs::read_to_string(self.file(label, key)).ok()?;
        let record: Record<T> = serde_json::from_str(&text).ok()?;
        (record.key == *key).then_some(Kept { value: record.value, wall_s: record.wall_s, fresh: false })
    }

    /// Keeps `value` as the result of `key`, in one atomic write.
    pub fn put<T: Serialize>(&self, label: &str, key: &RunKey, value: &T, wall_s: f64) -> anyhow::Result<()> {
        let record = Record { key: key.clone(), wall_s, value };
        output::write_atomic(&self.file(label, key), serde_json::to_string(&record)?.as_bytes())
    }

    /// The kept value of `key`, or the value of `run`, kept before it is returned.
    pub fn get_or_run<T: Serialize + DeserializeOwned>(
        &self,
        label: &str,
        key: &RunKey,
        run: impl FnOnce() -> anyhow::Result<T>,
    ) -> anyhow::Result<Kept<T>> {
        if let Some(kept) = self.get(label, key) {
            return Ok(kept);
        }
        let started = Instant::now();
        let value = run()?;
        let wall_s = started.elapsed().as_secs_f64();
        self.put(label, key, &value, wall_s)?;
        Ok(Kept { value, wall_s, fresh: true })
    }
}

/// Runs jobs `0..order.len()` side by side on `workers` threads, each
/// taking the next job of `order` when it is free; every job's result in job
/// order, `None` for a job left unstarted after another failed.
///
/// Plain threads, not a rayon pool's: every engine steps on a pool of its
/// own, and a rayon worker that waits for another pool takes on more of its
/// own jobs meanwhile. The runs then nest, a run's worker cannot return
/// before every run it took on since has finished, and a two-core machine
/// ran the diagnosis case study's twin on about one core.
pub fn side_by_side<T: Send, E: Send>(
    workers: usize,
    order: &[usize],
    run: impl Fn(usize) -> Result<T, E> + Sync,
) -> Vec<Option<Result<T, E>>> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Mutex;
    let (next, failed) = (AtomicUsize::new(0), AtomicBool::new(false));
    let results: Vec<Mutex<Option<Result<T, E>>>> = order.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, order.len().max(1)) {
            scope.spawn(|| {
                while !failed.load(Ordering::Relaxed) {
                    let Some(&j) = order.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                    let result = run(j);
                    failed.fetch_or(result.is_err(), Ordering::Relaxed);
                    *results[j].lock().expect("result slot") = Some(result);
                }
            });
        }
    });
    results.into_iter().map(|slot| slot.into_inner().expect("result slot")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(seed: u64) -> RunKey {
        RunKey::new("ut", "native", &crate::config::defaults(), &EffectSet::none(), seed)
    }

    #[test]
    fn jobs_side_by_side_come_back_in_job_order_and_stop_after_a_failure() {
        let order = [3, 0, 2, 1, 4];
        let all = side_by_side(2, &order, |j| Ok::<_, anyhow::Error>(j * 10));
        let values: Vec<usize> = all.into_iter().map(|r| r.unwrap().unwrap()).collect();
        assert_eq!(values, vec![0, 10, 20, 30, 40]);
        // One worker takes the jobs in `order`: job 0 fails, so 2, 1 and 4 never start.
        let one = side_by_side(1, &order, |j| if j == 0 { anyhow::bail!("job {j}") } else { Ok(j) });
        let started: Vec<bool> = one.iter().map(Option::is_some).collect();
        assert_eq!(started, vec![true, false, false, true, false]);
        assert!(one[0].as_ref().unwrap().is_err() && one[3].as_ref().unwrap().is_ok());
    }

    #[test]
    fn a_kept_run_is_read_back_and_not_run_again() {
        let dir = tempfile::tempdir().unwrap();
        let store = RunStore::open(dir.path()).unwrap();
        let first = store.get_or_run("ut", &key(1), || Ok(vec![1.5_f64, 2.0])).unwrap();
        assert!(first.fresh);
        let again = store.get_or_run::<Vec<f64>>("ut", &key(1), || anyhow::bail!("ran again")).unwrap();
        assert!(!again.fresh);
        assert_eq!(again.value, vec![1.5, 2.0]);
    }

    #[test]
    fn a_run_with_any_other_key_part_is_done_again() {
        let dir = tempfile::tempdir().unwrap();
        let store = RunStore::open(dir.path()).unwrap();
        store.put("ut", &key(1), &1.0_f64, 0.1).unwrap();
        let mut other_parameter = key(1);
        other_parameter.parameters["material"]["sb_emod_mpa"] = serde_json::json!(9.0);
        let mut other_build = key(1);
        other_build.code_revision.push_str("-other");
        for other in [key(2), other_parameter, other_build] {
            assert!(store.get::<f64>("ut", &other).is_none(), "{other:?} reused the run of seed 1");
        }
        // The same name holding another key (a hash collision or a hand edit) is not reused either.
        std::fs::copy(store.file("ut", &key(1)), store.file("ut", &key(2))).unwrap();
        assert!(store.get::<f64>("ut", &key(2)).is_none());
        assert_eq!(store.get::<f64>("ut", &key(1)).unwrap().value, 1.0);
    }

    #[test]
    fn a_damaged_file_is_redone_not_fatal() {
        let dir = tempfile::tempdir().unwrap();
        let store = RunStore::open(dir.path()).unwrap();
        std::fs::write(store.file("ut", &key(1)), "{\"key\": ").unwrap();
        let kept = store.get_or_run("ut", &key(1), || Ok(3_u32)).unwrap();
        assert!(kept.fresh);
        assert_eq!(store.get::<u32>("ut", &key(1)).unwrap().value, 3);
    }
}
