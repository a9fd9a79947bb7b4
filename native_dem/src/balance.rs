//! How much of a parallel stage each member of a team takes: as much as it
//! gets through while the others get through theirs, judged from the time
//! each member's part took to finish. What LAMMPS's `fix balance` does with
//! `weight time`, between the threads of one run.
//!
//! Why by time and not by count: on a shared host the two cores of a VM do
//! not run alike. A helper's core ran the same discs a fifth slower than the
//! caller's for a minute at a time (docs/performance.md), and an equal split
//! left the caller waiting through a sixth of every step.
//!
//! Results cannot depend on the split: each stage gives every disc the bits
//! one thread gives it, whoever runs which part.

use std::sync::Mutex;
use std::time::Instant;

use crossbeam_utils::CachePadded;

/// Stages between two looks at the members' times: enough that a look sees
/// a typical stage, not one the host interrupted, and few enough to follow
/// a host that changes from one second to the next. A new split costs about
/// three steps (the bonds shared out again: 0.2 ms on the default SLJ's
/// 60 µs steps), under 1 % at one move per look.
const LOOK_EVERY: usize = 400;

/// The least change of a member's fraction worth a new split: below it,
/// the times' own scatter would move the cut to and fro.
const LEAST_SHIFT: f64 = 0.004;

/// How far a look moves the split towards equal finishing times: half-way,
/// so that one noisy look cannot throw it far.
const STEP_TOWARDS: f64 = 0.5;

/// No member takes less than this many times an equal share, nor more than
/// its reciprocal: a member that was descheduled for a while still gets work
/// to time.
const LEAST_OF_EQUAL: f64 = 0.5;

/// Each member's fraction of a stage's work, and its times since the last look.
pub(crate) struct Balance {
    fractions: Vec<f64>,
    /// Pinned by the user: kept whatever the times say.
    pinned: bool,
    /// Each member's time from the stage's dispatch to the end of its part (ns).
    finish_ns: Vec<CachePadded<Mutex<Vec<u32>>>>,
    stages: usize,
}

impl Balance {
    /// Equal fractions for `members`.
    pub fn new(members: usize) -> Balance {
        let members = members.max(1);
        Balance {
            fractions: vec![1.0 / members as f64; members],
            pinned: false,
            finish_ns: (0..members).map(|_| CachePadded::new(Mutex::new(Vec::with_capacity(LOOK_EVERY)))).collect(),
            stages: 0,
        }
    }

    /// `fractions`, one for each member, kept from now on. Any positive
    /// numbers will do: they are scaled to add up to one.
    pub fn pinned(fractions: &[f64]) -> Balance {
        let total: f64 = fractions.iter().sum();
        assert!(
            !fractions.is_empty() && fractions.iter().all(|f| f.is_finite() && *f > 0.0) && total.is_finite(),
            "thread shares must be positive and finite: {fractions:?}"
        );
        Balance {
            fractions: fractions.iter().map(|f| f / total).collect(),
            pinned: true,
            ..Balance::new(fractions.len())
        }
    }

    pub fn members(&self) -> usize {
        self.fractions.len()
    }

    pub fn fractions(&self) -> &[f64] {
        &self.fractions
    }

    /// Where `n` items split into the members' runs: member m takes
    /// `cuts[m]..cuts[m + 1]`, of `members() + 1` cuts from 0 to `n`.
    pub fn cuts(&self, n: usize) -> Vec<usize> {
        cuts(&self.fractions, n)
    }

    /// Member `member`'s part of the stage dispatched at `dispatched` is done.
    /// Called by that member alone, once a stage.
    pub fn finished(&self, member: usize, dispatched: Instant) {
        let ns = dispatched.elapsed().as_nanos().min(u32::MAX as u128) as u32;
        if let Some(times) = self.finish_ns.get(member) {
            times.lock().unwrap_or_else(|e| e.into_inner()).push(ns);
        }
    }

    /// Once every [`LOOK_EVERY`] stages, moves the split towards equal
    /// finishing times. Returns whether it moved.
    pub fn look(&mut self) -> bool {
        self.stages += 1;
        if self.stages < LOOK_EVERY {
            return false;
        }
        self.stages = 0;
        let typical: Vec<Option<f64>> = (self.finish_ns.iter_mut())
            .map(|times| {
                let times = times.get_mut().unwrap_or_else(|e| e.into_inner());
                let median = median(times);
                times.clear();
                median
            })
            .collect();
        let Some(typical) = typical.into_iter().collect::<Option<Vec<f64>>>() else { return false };
        if self.pinned {
            return false;
        }
        let Some(next) = towards_equal_finish(&self.fractions, &typical) else { return false };
        let shift = next.iter().zip(&self.fractions).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if shift < LEAST_SHIFT {
            return false;
        }
        self.fractions = next;
        true
    }
}

/// Where `n` items split in `fractions` (adding up to one), as [`Balance::cuts`].
pub(crate) fn cuts(fractions: &[f64], n: usize) -> Vec<usize> {
    let mut cuts = Vec::with_capacity(fractions.len() + 1);
    let mut before = 0.0;
    cuts.push(0);
    for f in &fractions[..fractions.len().saturating_sub(1)] {
        before += f;
        cuts.push(((before * n as f64).round() as usize).clamp(*cuts.last().unwrap(), n));
    }
    cuts.push(n);
    cuts
}

/// The middle of the times (ns), none if there are none; reorders them.
fn median(times: &mut [u32]) -> Option<f64> {
    if times.is_empty() {
        return None;
    }
    let middle = times.len() / 2;
    Some(*times.select_nth_unstable(middle).1 as f64)
}

/// The fractions at which members that took `typical` for `fractions` of
/// the work would finish together, if each one's time grows with its part,
/// taken [`STEP_TOWARDS`] of the way from `fractions`. None if a time is zero.
fn towards_equal_finish(fractions: &[f64], typical: &[f64]) -> Option<Vec<f64>> {
    // A member's speed: its part of the work per unit of time.
    let speeds: Vec<f64> = fractions.iter().zip(typical).map(|(f, t)| f / t).collect();
    let total: f64 = speeds.iter().sum();
    if !(total.is_finite() && total > 0.0) || typical.iter().any(|&t| t <= 0.0) {
        return None;
    }
    let equal = 1.0 / fractions.len() as f64;
    let (least, most) = (LEAST_OF_EQUAL * equal, equal / LEAST_OF_EQUAL);
    let moved: Vec<f64> =
        (fractions.iter().zip(&speeds)).map(|(f, s)| (f + STEP_TOWARDS * (s / total - f)).clamp(least, most)).collect();
    let sum: f64 = moved.iter().sum();
    Some(moved.iter().map(|f| f / sum).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A member twice as fast as the other ends up with two thirds of the
    /// work, in a few looks, and then the split stays.
    #[test]
    fn the_split_moves_towards_equal_finishing_times_and_settles() {
        let mut fractions = vec![0.5, 0.5];
        for _ in 0..12 {
            // Member 0 takes 1 ns per unit of work, member 1 takes 2.
            let times = [fractions[0] * 1.0, fractions[1] * 2.0];
            fractions = towards_equal_finish(&fractions, &times).unwrap();
        }
        assert!((fractions[0] - 2.0 / 3.0).abs() < 1e-3, "{fractions:?}");
        let times = [fractions[0] * 1.0, fractions[1] * 2.0];
        let again = towards_equal_finish(&fractions, &times).unwrap();
        assert!((again[0] - fractions[0]).abs() < LEAST_SHIFT, "{again:?} after {fractions:?}");
    }

    #[test]
    fn a_member_that_seems_to_crawl_keeps_half_an_equal_share() {
        let next = towards_equal_finish(&[0.5, 0.5], &[1.0, 1e6]).unwrap();
        assert!(next[1] >= 0.25 - 1e-12 && (next[0] + next[1] - 1.0).abs() < 1e-12, "{next:?}");
        assert_eq!(towards_equal_finish(&[0.5, 0.5], &[1.0, 0.0]), None);
    }

    #[test]
    fn cuts_cover_every_item_once_in_order() {
        let balance = Balance::pinned(&[1.0, 3.0, 1.0]);
        assert_eq!(balance.cuts(100), vec![0, 20, 80, 100]);
        assert_eq!(balance.cuts(0), vec![0, 0, 0, 0]);
        assert_eq!(Balance::new(1).cuts(7), vec![0, 7]);
        let cuts = Balance::new(3).cuts(10);
        assert!(cuts.windows(2).all(|w| w[0] <= w[1]) && cuts[3] == 10, "{cuts:?}");
    }

    /// Looks come every [`LOOK_EVERY`] stages, from the members' recorded
    /// times; a pinned split never moves.
    #[test]
    fn a_look_reads_the_recorded_times_and_a_pinned_split_stays() {
        for pinned in [false, true] {
            let mut balance = if pinned { Balance::pinned(&[1.0, 1.0]) } else { Balance::new(2) };
            let mut moved = 0;
            for _ in 0..2 * LOOK_EVERY {
                let dispatched = Instant::now();
                balance.finished(0, dispatched);
                std::thread::sleep(std::time::Duration::from_micros(50));
                balance.finished(1, dispatched);
                moved += usize::from(balance.look());
            }
            if pinned {
                assert_eq!((moved, balance.fractions()), (0, &[0.5, 0.5][..]));
            } else {
                assert!(moved >= 1 && balance.fractions()[0] > 0.6, "{moved} moves: {:?}", balance.fractions());
            }
        }
    }
}
