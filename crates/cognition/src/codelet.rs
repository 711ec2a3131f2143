//! The cognition actor's adapter: [`Salience`] in; [`Command`], [`AttentionControl`]
//! and [`StepLog`] out. A salience message of step 0 starts a new episode, seeded from
//! the run's seed and the episode number.

use crate::{Choice, Cognition, Emphasis, EpisodeEnd, Observation, WinnerInfo, episode_seed};
use marta_runtime::messages::{
    AttentionControl, Command, Message, Salience, StepLog, command_kind, salience_flags,
};
use marta_runtime::{Codelet, CodeletError};

/// The cognitive system and the run it belongs to.
pub struct CognitionCodelet {
    cognition: Cognition,
    episodes: u32,
    run_seed: u64,
    episode: u32,
}

impl CognitionCodelet {
    /// Wraps a cognitive system for a run of `episodes` episodes.
    pub fn new(cognition: Cognition, episodes: u32, run_seed: u64) -> Self {
        Self {
            cognition,
            episodes,
            run_seed,
            episode: 0,
        }
    }

    /// The cognitive system (its memory, after training).
    pub fn cognition(&self) -> &Cognition {
        &self.cognition
    }

    /// Hands the cognitive system back.
    pub fn into_cognition(self) -> Cognition {
        self.cognition
    }
}

/// The `StepLog::end` code of an episode end.
pub fn end_code(end: Option<EpisodeEnd>) -> u32 {
    match end {
        None => 0,
        Some(EpisodeEnd::Fell) => 1,
        Some(EpisodeEnd::JointLimit) => 2,
        Some(EpisodeEnd::NoSalience) => 3,
        Some(EpisodeEnd::MaxSteps) => 4,
    }
}

impl Codelet for CognitionCodelet {
    const NAME: &'static str = "cognition";
    type Input<'a> = &'a Salience;
    type Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog);

    fn process(
        &mut self,
        s: &Salience,
        (command, control, log): (&mut Command, &mut AttentionControl, &mut StepLog),
    ) -> Result<(), CodeletError> {
        s.check()?;
        let (episode, step) = (s.header.episode, s.header.step);
        // A new episode starts at its step 0, or (free-running, where frames can be
        // skipped) at the first message of a new episode number.
        if step == 0 || episode != self.episode {
            self.episode = episode;
            let seed = episode_seed(self.run_seed, self.cognition.stage(), episode);
            self.cognition.begin_episode(episode, self.episodes, seed);
        }
        let winner = (s.flags & salience_flags::WINNER != 0).then_some(WinnerInfo {
            cell: s.winner_cell as usize,
            top_down: s.flags & salience_flags::WINNER_TOP_DOWN != 0,
            color: s.winner_color,
            depth: s.winner_depth,
            moving: s.flags & salience_flags::WINNER_MOVING != 0,
        });
        let obs = Observation {
            salience: &s.salience,
            winner,
            top_down_at_winner: (s.emphasis != 0 && winner.is_some())
                .then_some(s.top_down_at_winner),
            fell: s.flags & salience_flags::FELL != 0,
            limit_exceeded: s.flags & salience_flags::LIMIT_EXCEEDED != 0,
        };
        let actions = self.cognition.actions() as u32;
        let r = self.cognition.step(&obs);
        log.state = u32::from(r.state);
        log.new_row = u32::from(r.new_row);
        log.reward = [
            r.reward.new_row,
            r.reward.actuator,
            r.reward.top_down,
            r.reward.penalty,
        ];
        log.epsilon = r.epsilon;
        log.curiosity = r.curiosity;
        log.end = end_code(r.end);
        log.actions = actions;
        log.q_values = r.q_values;
        log.choice = match r.choice {
            Some(Choice::Explore) => 0,
            Some(Choice::Exploit) => 1,
            Some(Choice::Curious) => 2,
            None => 3,
        };
        match r.command {
            Some(c) => {
                log.action = u32::from(c.action);
                command.kind = command_kind::STEP;
                command.action = u32::from(c.action);
                command.yaw_delta = c.yaw_delta;
                command.pitch_delta = c.pitch_delta;
                control.emphasis = match c.emphasis {
                    None => 0,
                    Some(Emphasis::Color) => 1,
                    Some(Emphasis::Distance) => 2,
                    Some(Emphasis::Region) => 3,
                };
                control.goal_color = c.goals.color;
                control.goal_distance = c.goals.distance;
                control.goal_region = c.goals.region as u32;
                control.fovea = c.fovea as u32;
            }
            None => {
                log.action = 0;
                command.kind = command_kind::STEP;
                command.action = 0;
                command.yaw_delta = 0.0;
                command.pitch_delta = 0.0;
            }
        }
        command.stamp(episode, step);
        control.stamp(episode, step);
        log.stamp(episode, step);
        Ok(())
    }
}
