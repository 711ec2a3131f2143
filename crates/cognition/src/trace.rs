//! Stage 4 (ours, not the paper's): working memory's trace of a lost Pioneer, and the
//! reacquisition the world judges when it comes out from behind a screen.
//!
//! The trace is the agent's own: the winner "is on the Pioneer" when its block has the
//! configured goal colour (the Pioneer's red), as attention described it. When such a
//! winner is followed by a step whose winner is not, the trace keeps the cell where it
//! was lost and counts its age; it ends when the winner is on the Pioneer again or
//! after `span` steps. Reacquisition reads the world's truth (the sim's sighting
//! flags), as the fall and the joint limits do.

use crate::WinnerInfo;
use crate::config::TraceConfig;
use crate::reward::{FeatureTolerance, has_goal_color};

/// State bit: a trace is active.
pub const ACTIVE: u32 = 1 << 16;
/// State bit: the trace's cell lies in the right half of the image (columns 8–15).
pub const RIGHT: u32 = 1 << 17;

/// What the world saw of the Pioneer this step (the sim's truth; cognition reads it
/// only to judge reacquisition).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sighting {
    /// A screen stands between the camera and the Pioneer.
    pub hidden: bool,
    /// The Pioneer lies in the gaze cone.
    pub in_gaze: bool,
}

/// A trace: where the Pioneer was lost and how long ago.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Trace {
    /// The cell of the 16×16 grid where the winner last was on it.
    pub cell: usize,
    /// Steps since the loss (0 at the step of the loss).
    pub age: u32,
}

/// Working memory's trace over an episode.
#[derive(Debug, Clone, Default)]
pub struct TraceMemory {
    /// The winner's cell last step, when it was on the Pioneer.
    seen: Option<usize>,
    trace: Option<Trace>,
}

impl TraceMemory {
    /// Forgets everything (an episode begins).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// The active trace, if any.
    pub fn trace(&self) -> Option<Trace> {
        self.trace
    }

    /// Updates from this step's winner: on the Pioneer clears the trace; its loss
    /// starts one; otherwise the trace ages and ends after `span` steps.
    pub fn update(
        &mut self,
        winner: Option<&WinnerInfo>,
        goal: [f32; 3],
        tol: &FeatureTolerance,
        span: u32,
    ) {
        let on = winner.filter(|w| has_goal_color(w.color, goal, tol));
        match (on, self.seen) {
            (Some(w), _) => {
                self.seen = Some(w.cell);
                self.trace = None;
            }
            (None, Some(cell)) => {
                self.seen = None;
                self.trace = Some(Trace { cell, age: 0 });
            }
            (None, None) => {
                self.trace = self
                    .trace
                    .map(|t| Trace {
                        age: t.age + 1,
                        ..t
                    })
                    .filter(|t| t.age < span);
            }
        }
    }

    /// The trace's state bits: [`ACTIVE`], and [`RIGHT`] for its side.
    pub fn bits(&self) -> u32 {
        self.trace
            .map_or(0, |t| ACTIVE | if t.cell % 16 >= 8 { RIGHT } else { 0 })
    }
}

/// The reacquisition judge: a reappearance opens a window of `window` steps (the step
/// it comes out is the first); the first step in it with the Pioneer in the gaze cone
/// is a reacquisition, paid once.
#[derive(Debug, Clone, Copy, Default)]
pub struct Reacquisition {
    hidden: bool,
    left: u32,
}

/// One step's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reappearance {
    /// The Pioneer came out from behind a screen at this step.
    pub reappeared: bool,
    /// The gaze cone held it within the window (paid).
    pub reacquired: bool,
}

impl Reacquisition {
    /// Forgets everything (an episode begins).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Judges this step's sighting.
    pub fn judge(&mut self, s: Sighting, cfg: &TraceConfig) -> Reappearance {
        let reappeared = self.hidden && !s.hidden;
        self.hidden = s.hidden;
        if reappeared {
            self.left = cfg.window;
        }
        let open = self.left > 0;
        let reacquired = open && s.in_gaze;
        self.left = if reacquired || !open {
            0
        } else {
            self.left - 1
        };
        Reappearance {
            reappeared,
            reacquired,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: [f32; 3] = [139.0, 15.0, 12.0];
    const GREY: [f32; 3] = [100.0, 100.0, 100.0];

    fn winner(cell: usize, color: [f32; 3]) -> WinnerInfo {
        WinnerInfo {
            cell,
            top_down: false,
            color,
            depth: 2.0,
            moving: false,
        }
    }

    fn tol() -> FeatureTolerance {
        crate::CognitionConfig::default().feature_tolerance()
    }

    #[test]
    fn losing_a_red_winner_starts_a_trace_that_ages_and_ends() {
        let mut m = TraceMemory::default();
        m.update(Some(&winner(16 * 5 + 11, RED)), RED, &tol(), 3);
        assert_eq!(m.bits(), 0);
        m.update(Some(&winner(3, GREY)), RED, &tol(), 3);
        assert_eq!(
            m.trace(),
            Some(Trace {
                cell: 16 * 5 + 11,
                age: 0
            })
        );
        assert_eq!(m.bits(), ACTIVE | RIGHT);
        m.update(None, RED, &tol(), 3);
        m.update(None, RED, &tol(), 3);
        assert_eq!(m.trace().map(|t| t.age), Some(2));
        m.update(None, RED, &tol(), 3);
        assert_eq!(m.trace(), None, "ends after span steps");
        m.update(Some(&winner(16 * 2 + 1, RED)), RED, &tol(), 3);
        m.update(None, RED, &tol(), 3);
        assert_eq!(m.bits(), ACTIVE, "lost on the left");
        m.update(Some(&winner(0, RED)), RED, &tol(), 3);
        assert_eq!(m.trace(), None, "seen again");
    }

    #[test]
    fn a_reappearance_pays_once_when_the_gaze_holds_it_within_the_window() {
        let cfg = TraceConfig {
            window: 3,
            ..TraceConfig::default()
        };
        let mut r = Reacquisition::default();
        let hidden = Sighting {
            hidden: true,
            in_gaze: false,
        };
        let out = Sighting::default();
        let gazed = Sighting {
            hidden: false,
            in_gaze: true,
        };
        assert_eq!(r.judge(out, &cfg), Reappearance::default());
        r.judge(hidden, &cfg);
        let first = r.judge(out, &cfg);
        assert!(first.reappeared && !first.reacquired);
        assert!(!r.judge(out, &cfg).reacquired);
        assert!(r.judge(gazed, &cfg).reacquired, "third step of the window");
        assert!(!r.judge(gazed, &cfg).reacquired, "paid once");
        r.judge(hidden, &cfg);
        for _ in 0..3 {
            assert!(!r.judge(out, &cfg).reacquired);
        }
        assert!(!r.judge(gazed, &cfg).reacquired, "the window has closed");
    }
}
