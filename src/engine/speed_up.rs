//! A rise of the prescribed motions' speed during a run, as plain data that
//! every engine follows step by step (the LIGGGHTS worker includes this file
//! on its own, as it does the run records).

use serde::{Deserialize, Serialize};

/// A rise of every motion's speed partway through a run, for a test whose
/// model is rate-independent once its slow start has been read (the UT's
/// moduli and Poisson ratio): during step n the motions move at
/// `factor_at(n)` times their velocity, 1 up to `from_step`, rising linearly
/// to `factor` at `to_step`, and `factor` after.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedUp {
    pub from_step: u64,
    pub to_step: u64,
    pub factor: f64,
}

impl SpeedUp {
    /// The speed multiple during step `step` (counted from 1).
    pub fn factor_at(&self, step: u64) -> f64 {
        if step <= self.from_step {
            1.0
        } else if step >= self.to_step {
            self.factor
        } else {
            1.0 + (self.factor - 1.0) * (step - self.from_step) as f64 / (self.ramp_steps() as f64)
        }
    }

    fn ramp_steps(&self) -> u64 {
        self.to_step.saturating_sub(self.from_step).max(1)
    }

    /// Σ factor_at(n) for n = 1..=steps: the travel after `steps`, in steps at ×1.
    pub fn travel(&self, steps: u64) -> f64 {
        let within = steps.min(self.to_step);
        let ramp = within.saturating_sub(self.from_step) as f64;
        within as f64
            + (self.factor - 1.0) / self.ramp_steps() as f64 * ramp * (ramp + 1.0) / 2.0
            + self.factor * steps.saturating_sub(within) as f64
    }

    /// The fewest steps whose travel reaches `base_steps` at ×1.
    pub fn steps_for(&self, base_steps: f64) -> u64 {
        let (mut lo, mut hi) = (0u64, base_steps.max(0.0).ceil() as u64);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.travel(mid) >= base_steps {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::SpeedUp;

    const RAMP: SpeedUp = SpeedUp { from_step: 20, to_step: 57, factor: 2.5 };

    #[test]
    fn the_travel_is_the_sum_of_the_steps_speeds() {
        let mut sum = 0.0;
        for steps in 1..=120 {
            sum += RAMP.factor_at(steps);
            assert!(
                (RAMP.travel(steps) - sum).abs() < 1e-9 * sum,
                "after {steps} steps: {} vs {sum}",
                RAMP.travel(steps)
            );
        }
        assert_eq!(RAMP.factor_at(20), 1.0);
        assert_eq!(RAMP.factor_at(57), 2.5);
    }

    #[test]
    fn steps_for_is_the_fewest_steps_that_cover_a_travel() {
        for base in [0.0, 7.0, 20.0, 20.5, 33.3, 80.0, 400.0] {
            let n = RAMP.steps_for(base);
            assert!(RAMP.travel(n) >= base, "{n} steps travel {} < {base}", RAMP.travel(n));
            assert!(n == 0 || RAMP.travel(n - 1) < base, "{} steps already travel {base}", n - 1);
        }
    }
}
