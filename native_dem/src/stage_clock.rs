//! Where a solver's steps spent their wall time, stage by stage: what
//! LAMMPS prints after a run as its loop-time breakdown (Pair, Bond, Neigh,
//! …). Keeping it costs five clock reads a step, far below a step's cost.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::team::TeamWaits;

/// Wall time of every step so far, by stage, and what the threads' waits cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeByStage {
    pub steps: u64,
    /// First half kick, drift, and the check whether the list still holds.
    pub kick_and_drift_s: f64,
    /// Neighbour list rebuilds.
    pub neighbour_update_s: f64,
    /// Bonds, contacts, local damping and the second half kick.
    pub forces_s: f64,
    /// External work and the energy-balance check.
    pub other_s: f64,
    /// Of the stages' time, what the calling thread spent waiting for its
    /// helpers (0 on one thread).
    pub waiting_for_threads_s: f64,
    /// Items of a helper's own run that the calling thread ran, as the
    /// helper had not come for them: a sign of a host that did not schedule it.
    pub helper_items_run_by_caller: u64,
}

impl TimeByStage {
    pub fn total_s(&self) -> f64 {
        self.kick_and_drift_s + self.neighbour_update_s + self.forces_s + self.other_s
    }

    /// Two runs' times, as one run of both.
    pub fn plus(self, other: TimeByStage) -> TimeByStage {
        TimeByStage {
            steps: self.steps + other.steps,
            kick_and_drift_s: self.kick_and_drift_s + other.kick_and_drift_s,
            neighbour_update_s: self.neighbour_update_s + other.neighbour_update_s,
            forces_s: self.forces_s + other.forces_s,
            other_s: self.other_s + other.other_s,
            waiting_for_threads_s: self.waiting_for_threads_s + other.waiting_for_threads_s,
            helper_items_run_by_caller: self.helper_items_run_by_caller + other.helper_items_run_by_caller,
        }
    }

    /// One line for a person: each stage's share of the steps' time.
    pub fn describe(&self) -> String {
        let total = self.total_s();
        let share = |s: f64| if total > 0.0 { 100.0 * s / total } else { 0.0 };
        let mut line = format!(
            "steps {total:.1} s: kick and drift {:.0} %, neighbour update {:.0} %, forces {:.0} %, other {:.0} %",
            share(self.kick_and_drift_s),
            share(self.neighbour_update_s),
            share(self.forces_s),
            share(self.other_s)
        );
        if self.waiting_for_threads_s > 0.0 || self.helper_items_run_by_caller > 0 {
            line.push_str(&format!(
                "; waiting for threads {:.0} %, {} helper items run by the calling thread",
                share(self.waiting_for_threads_s),
                self.helper_items_run_by_caller
            ));
        }
        line
    }
}

/// Accumulates [`TimeByStage`] as the steps run: [`lap`](Self::lap) after
/// each stage charges the time since the last lap to it.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct StageClock {
    steps: u64,
    spent: [Duration; 4],
}

/// The stages a step's time is charged to, in step order.
#[derive(Clone, Copy)]
pub(crate) enum Stage {
    KickAndDrift = 0,
    NeighbourUpdate = 1,
    Forces = 2,
    Other = 3,
}

impl StageClock {
    /// The stage just done ran from `since` to now; returns now.
    #[inline(always)]
    pub fn lap(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        self.spent[stage as usize] += now - since;
        now
    }

    pub fn count_step(&mut self) {
        self.steps += 1;
    }

    pub fn reading(&self, waits: TeamWaits) -> TimeByStage {
        let s = |stage: Stage| self.spent[stage as usize].as_secs_f64();
        TimeByStage {
            steps: self.steps,
            kick_and_drift_s: s(Stage::KickAndDrift),
            neighbour_update_s: s(Stage::NeighbourUpdate),
            forces_s: s(Stage::Forces),
            other_s: s(Stage::Other),
            waiting_for_threads_s: waits.caller_waited_s,
            helper_items_run_by_caller: waits.caller_ran_helpers_items,
        }
    }
}
