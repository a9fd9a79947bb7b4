//! The threads a solver's parallel stages run on: the calling thread and
//! helpers of its own, which wait for the next stage spinning and, after a
//! while without work, asleep. A stage is a set of items any member may take,
//! each member its own ones first.
//!
//! Why not rayon's fork and join, as elsewhere: a step has three parallel
//! stages of 30–300 µs each, and on the project's 2-core VMs a join that has
//! to wake the other thread cost 20–50 µs (docs/performance.md). A helper
//! spinning between the stages of a step picks the next one up within a
//! cache-line transfer.

use std::cell::UnsafeCell;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::Relaxed, Ordering::SeqCst};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a helper spins for the next stage before it sleeps: longer than
/// the serial work between the stages of a step, shorter than a pause for
/// output.
const SPIN_BEFORE_SLEEP: Duration = Duration::from_micros(200);

type Job = dyn Fn(usize) + Sync;

/// `stage_and_unclaimed` holds the stage number in its high half and, in
/// its low half, one bit for each of the stage's items not yet claimed: a
/// claim names the stage it is for and the item it takes, so a member
/// late for a stage can claim nothing of the next one.
const UNCLAIMED_BITS: u32 = 32;

/// Most items one stage may have: one bit each in `stage_and_unclaimed`.
pub(crate) const MAX_ITEMS: usize = UNCLAIMED_BITS as usize;

struct Shared {
    stage_and_unclaimed: AtomicU64,
    /// The current stage's job, valid while it runs (see `run`), and its
    /// item count, which only tells each member where its own items begin.
    job: UnsafeCell<Option<&'static Job>>,
    items: AtomicUsize,
    size: usize,
    finished: AtomicUsize,
    panicked: AtomicBool,
    quit: AtomicBool,
    sleeping: AtomicUsize,
    wake: (Mutex<()>, Condvar),
}

// SAFETY: `job` is written only by the dispatching thread between stages,
// when every item of the last stage has finished, and read only by a
// thread holding a claim on an item of the current stage.
unsafe impl Sync for Shared {}

impl Shared {
    fn stage(&self) -> u64 {
        self.stage_and_unclaimed.load(SeqCst) >> UNCLAIMED_BITS
    }

    /// Claims and runs items of `stage` until none is left, `member`'s own
    /// first: the items of a stage split into one run per member, and each
    /// member starts at its run's first item and goes on past its end. So
    /// a member takes the same items stage after stage and step after step,
    /// and the discs they cover stay in its core's caches; a member the
    /// system has not scheduled leaves its items to the others.
    /// Returns how many of the items it ran were another member's own.
    fn work_on(&self, stage: u64, member: usize) -> u64 {
        let items = self.items.load(SeqCst);
        let own_from = member * items / self.size;
        let own_to = (member + 1) * items / self.size;
        let mut others = 0;
        loop {
            let now = self.stage_and_unclaimed.load(SeqCst);
            let unclaimed = now as u32;
            if now >> UNCLAIMED_BITS != stage || unclaimed == 0 {
                return others;
            }
            let item = next_item(unclaimed, own_from);
            if self.stage_and_unclaimed.compare_exchange(now, now & !(1 << item), SeqCst, SeqCst).is_err() {
                continue;
            }
            others += u64::from(!(own_from..own_to).contains(&(item as usize)));
            // SAFETY: the stage cannot end, nor its job change, before this
            // claimed item counts itself finished.
            let job = unsafe { *self.job.get() }.expect("a stage has a job");
            if panic::catch_unwind(AssertUnwindSafe(|| job(item as usize))).is_err() {
                self.panicked.store(true, SeqCst);
            }
            self.finished.fetch_add(1, SeqCst);
        }
    }
}

/// The first of the `unclaimed` items (a bit each) from `own_from` on,
/// or the first of all once none is left there. `unclaimed` is not 0.
fn next_item(unclaimed: u32, own_from: usize) -> u32 {
    let from_own = unclaimed & u32::MAX.checked_shl(own_from as u32).unwrap_or(0);
    if from_own != 0 {
        from_own.trailing_zeros()
    } else {
        unclaimed.trailing_zeros()
    }
}

/// The calling thread and `size − 1` helpers. Each stage is a number of
/// items, and any member runs any item it claims first; so a helper the
/// system has not scheduled delays nothing, as the caller takes its items.
/// Each member reaches for its own items first, so that run after run the
/// same core works on the same discs. Results cannot depend on who ran
/// what: items write disjoint data.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
    stages: AtomicU64,
    caller_waited_ns: AtomicU64,
    caller_ran_others_items: AtomicU64,
}

impl Team {
    pub fn new(size: usize) -> Team {
        let shared = Arc::new(Shared {
            stage_and_unclaimed: AtomicU64::new(0),
            job: UnsafeCell::new(None),
            items: AtomicUsize::new(0),
            size: size.max(1),
            finished: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            quit: AtomicBool::new(false),
            sleeping: AtomicUsize::new(0),
            wake: (Mutex::new(()), Condvar::new()),
        });
        let helpers = (1..size.max(1))
            .map(|member| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("native-dem-{member}"))
                    .spawn(move || helper(&shared, member))
                    .expect("spawn a solver thread")
            })
            .collect();
        Team {
            shared,
            helpers,
            stages: AtomicU64::new(0),
            caller_waited_ns: AtomicU64::new(0),
            caller_ran_others_items: AtomicU64::new(0),
        }
    }

    pub fn size(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Runs `job(item)` once for every item in `0..items` (at most
    /// [`MAX_ITEMS`]) and returns when all are done. A panic in any item is
    /// raised here, after every member has let go of what the job borrows.
    pub fn run(&self, items: usize, job: &(dyn Fn(usize) + Sync)) {
        assert!(items <= MAX_ITEMS, "a stage of {items} items; a team runs at most {MAX_ITEMS}");
        let shared = &*self.shared;
        // SAFETY: the job's borrows outlive its use: an item is run only
        // under a claim on this stage, and this call returns (or unwinds)
        // only once every item has finished.
        let job: &'static Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync + '_), &'static Job>(job) };
        // SAFETY: between stages, so no thread holds a claim that reads it.
        unsafe { *shared.job.get() = Some(job) };
        shared.items.store(items, SeqCst);
        shared.finished.store(0, SeqCst);
        let stage = shared.stage() + 1;
        let unclaimed = u32::MAX.checked_shr(MAX_ITEMS as u32 - items as u32).unwrap_or(0);
        shared.stage_and_unclaimed.store(stage << UNCLAIMED_BITS | u64::from(unclaimed), SeqCst);
        if shared.sleeping.load(SeqCst) > 0 {
            let _guard = shared.wake.0.lock().unwrap_or_else(|e| e.into_inner());
            shared.wake.1.notify_all();
        }
        let taken_over = shared.work_on(stage, 0);
        let waiting = (shared.finished.load(SeqCst) < items).then(Instant::now);
        let mut spins = 0u32;
        while shared.finished.load(SeqCst) < items {
            // Past a short spin, give the core away: on a machine with more
            // threads than cores, the helper running the last item may be
            // waiting for it.
            spins = spins.saturating_add(1);
            if spins < 4096 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        // The caller's own counters: no other thread touches them.
        let waited_ns = waiting.map_or(0, |t| t.elapsed().as_nanos() as u64);
        self.caller_waited_ns.fetch_add(waited_ns, Relaxed);
        self.caller_ran_others_items.fetch_add(taken_over, Relaxed);
        self.stages.fetch_add(1, Relaxed);
        if shared.panicked.swap(false, SeqCst) {
            panic!("a native solver thread panicked");
        }
    }

    /// What the stages run so far cost the caller in waiting, and how often
    /// it ran an item of a helper's own run: a helper late to a stage (on a
    /// machine that had not scheduled it) leaves its items to the caller.
    pub fn waits(&self) -> TeamWaits {
        TeamWaits {
            stages: self.stages.load(Relaxed),
            caller_waited_s: self.caller_waited_ns.load(Relaxed) as f64 * 1e-9,
            caller_ran_helpers_items: self.caller_ran_others_items.load(Relaxed),
        }
    }
}

/// A team's waits over the stages it has run ([`Team::waits`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TeamWaits {
    pub stages: u64,
    /// Time the caller spun, its own items done, for the helpers to finish theirs.
    pub caller_waited_s: f64,
    /// Items of the helpers' own runs the caller ran, as they had not claimed them.
    pub caller_ran_helpers_items: u64,
}

impl TeamWaits {
    pub fn plus(self, other: TeamWaits) -> TeamWaits {
        TeamWaits {
            stages: self.stages + other.stages,
            caller_waited_s: self.caller_waited_s + other.caller_waited_s,
            caller_ran_helpers_items: self.caller_ran_helpers_items + other.caller_ran_helpers_items,
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.quit.store(true, SeqCst);
        let next = (self.shared.stage() + 1) << UNCLAIMED_BITS;
        self.shared.stage_and_unclaimed.store(next, SeqCst);
        {
            let _guard = self.shared.wake.0.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.wake.1.notify_all();
        }
        for helper in self.helpers.drain(..) {
            let _ = helper.join();
        }
    }
}

fn helper(shared: &Shared, member: usize) {
    let mut seen = 0;
    loop {
        seen = next_stage(shared, seen);
        if shared.quit.load(SeqCst) {
            return;
        }
        shared.work_on(seen, member);
    }
}

/// Waits for a stage after `seen`: spinning first, then asleep.
fn next_stage(shared: &Shared, seen: u64) -> u64 {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        let stage = shared.stage();
        if stage != seen {
            return stage;
        }
        std::hint::spin_loop();
        spins = spins.wrapping_add(1);
        if spins % 1024 == 0 && start.elapsed() > SPIN_BEFORE_SLEEP {
            break;
        }
    }
    // Counted as sleeping before the last look, so that a dispatcher that
    // starts a stage after that look also sees the count and wakes us.
    shared.sleeping.fetch_add(1, SeqCst);
    let mut guard = shared.wake.0.lock().unwrap_or_else(|e| e.into_inner());
    let stage = loop {
        let stage = shared.stage();
        if stage != seen {
            break stage;
        }
        guard = shared.wake.1.wait(guard).unwrap_or_else(|e| e.into_inner());
    };
    drop(guard);
    shared.sleeping.fetch_sub(1, SeqCst);
    stage
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_runs_once_per_stage_also_after_the_helpers_slept() {
        let team = Team::new(3);
        let counts: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for stage in 0..200 {
            team.run(3, &|item| {
                counts[item].fetch_add(1, SeqCst);
            });
            if stage % 50 == 0 {
                // Long enough for the helpers to fall asleep.
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        assert!(counts.iter().all(|c| c.load(SeqCst) == 200), "{counts:?}");
    }

    #[test]
    fn a_member_takes_its_own_items_first_and_then_the_others_in_turn() {
        // Four items on two members: member 1's own run is items 2 and 3.
        assert_eq!(next_item(0b1111, 2), 2);
        assert_eq!(next_item(0b1011, 2), 3);
        assert_eq!(next_item(0b0011, 2), 0);
        assert_eq!(next_item(0b0010, 2), 1);
        assert_eq!(next_item(0b1111, 0), 0);
        assert_eq!(next_item(0b1000, 0), 3);
        assert_eq!(next_item(1 << 31, 31), 31);
        assert_eq!(next_item(1, 31), 0);
    }

    #[test]
    fn a_stage_of_the_most_items_runs_each_once() {
        let team = Team::new(2);
        let counts: Vec<AtomicUsize> = (0..MAX_ITEMS).map(|_| AtomicUsize::new(0)).collect();
        for _ in 0..50 {
            team.run(MAX_ITEMS, &|item| {
                counts[item].fetch_add(1, SeqCst);
            });
        }
        assert!(counts.iter().all(|c| c.load(SeqCst) == 50), "{counts:?}");
    }

    #[test]
    fn the_caller_counts_its_wait_and_the_helpers_items_it_ran() {
        let team = Team::new(2);
        // Items 4–7 are the helper's own; item 4 takes 60 ms, whoever runs it.
        let slow = Duration::from_millis(60);
        let ran_slow_item = AtomicUsize::new(usize::MAX);
        team.run(8, &|item| {
            if item == 4 {
                std::thread::sleep(slow);
                let caller = std::thread::current().name().is_none_or(|n| !n.starts_with("native-dem-"));
                ran_slow_item.store(usize::from(!caller), SeqCst);
            }
        });
        let waits = team.waits();
        assert_eq!(waits.stages, 1);
        if ran_slow_item.load(SeqCst) == 1 {
            // The helper was on item 4 meanwhile: the caller ran 5–7 and waited out the rest.
            assert!(waits.caller_ran_helpers_items >= 3, "{waits:?}");
            assert!(waits.caller_waited_s > 0.5 * slow.as_secs_f64(), "{waits:?}");
        } else {
            // The helper was late: the caller ran item 4 itself.
            assert!(waits.caller_ran_helpers_items >= 1, "{waits:?}");
            assert!(waits.caller_waited_s < slow.as_secs_f64(), "{waits:?}");
        }
        team.run(2, &|_| {});
        assert_eq!(team.waits().stages, 2);
    }

    #[test]
    fn a_panicking_item_reaches_the_caller_and_the_team_goes_on() {
        let team = Team::new(2);
        let caught = panic::catch_unwind(AssertUnwindSafe(|| {
            team.run(2, &|item| {
                if item == 1 {
                    panic!("an item fails");
                }
            })
        }));
        assert!(caught.is_err());
        let ran = AtomicUsize::new(0);
        team.run(5, &|_| {
            ran.fetch_add(1, SeqCst);
        });
        assert_eq!(ran.load(SeqCst), 5);
    }
}
