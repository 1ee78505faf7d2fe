//! The time from an observation to its action's effect (`control.action_delay_s`):
//! actions in flight between the policy and the arm, as on a robot driven
//! over RTDE (a command arrives some milliseconds after the state it answers).

use std::collections::VecDeque;

use super::resolved_rate::Action;

/// Actions given but not yet in effect, and the one in effect. Time counts
/// in physics steps since the episode's start; each episode starts a new one
/// (its delay may be drawn).
#[derive(Debug, Clone, Default)]
pub struct ActionDelay {
    /// Physics steps from an action's giving to its effect.
    delay_substeps: u64,
    /// (the physics step it takes effect at, the action), oldest first.
    pending: VecDeque<(u64, Action)>,
    in_effect: Action,
}

impl ActionDelay {
    /// A delay of `delay_s` seconds, rounded to whole physics steps of `dt_s`.
    pub fn new(delay_s: f64, dt_s: f64) -> Self {
        Self { delay_substeps: (delay_s / dt_s).round() as u64, ..Self::default() }
    }

    /// The delay in physics steps.
    pub fn delay_substeps(&self) -> u64 {
        self.delay_substeps
    }

    /// `action` was given at physics step `now`: it takes effect at `now + delay`.
    pub fn give(&mut self, now: u64, action: Action) {
        self.pending.push_back((now + self.delay_substeps, action));
    }

    /// Moves to physics step `now`: every action due by then takes effect
    /// (the newest stays). True if the action in effect changed here.
    pub fn advance(&mut self, now: u64) -> bool {
        let mut changed = false;
        while self.pending.front().is_some_and(|(due, _)| *due <= now) {
            self.in_effect = self.pending.pop_front().expect("a front").1;
            changed = true;
        }
        changed
    }

    /// The physics step at which the next action in flight takes effect.
    pub fn next_change(&self) -> Option<u64> {
        self.pending.front().map(|(due, _)| *due)
    }

    /// The action in effect.
    pub fn in_effect(&self) -> Action {
        self.in_effect
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(v: f64) -> Action {
        Action { v_y_m_s: v, omega_rad_s: -v }
    }

    #[test]
    fn an_action_takes_effect_the_delay_later_and_the_previous_one_holds_until_then() {
        // 12 physics steps a control step, a delay of 5.
        let mut d = ActionDelay::new(5.0 / 240.0, 1.0 / 240.0);
        assert_eq!(d.delay_substeps(), 5);
        d.give(0, a(1.0));
        assert!(!d.advance(0));
        assert_eq!(d.in_effect(), Action::default(), "standing still until the first action arrives");
        assert_eq!(d.next_change(), Some(5));
        assert!(!d.advance(4));
        assert!(d.advance(5));
        assert_eq!(d.in_effect(), a(1.0));
        d.give(12, a(2.0));
        assert!(!d.advance(16));
        assert_eq!(d.in_effect(), a(1.0));
        assert!(d.advance(17));
        assert_eq!(d.in_effect(), a(2.0));
    }

    #[test]
    fn no_delay_puts_an_action_in_effect_at_once() {
        let mut d = ActionDelay::new(0.0, 1.0 / 240.0);
        d.give(7, a(3.0));
        assert!(d.advance(7));
        assert_eq!(d.in_effect(), a(3.0));
    }
}
