//! The cognition actor's adapter: [`Salience`] and the [`Body`] in; [`Command`],
//! [`AttentionControl`] and [`StepLog`] out. A salience message that begins an
//! episode begins cognition's episode, seeded from the run's seed and its number.

use crate::{
    Choice, Cognition, Decision, Emphasis, EpisodeEnd, Observation, Stage, WinnerInfo, episode_seed,
};
use marta_runtime::messages::optional;
use marta_runtime::messages::{
    AttentionControl, Body, Command, CommandKind, Message, Salience, StepLog, body_flags,
    salience_flags, sighting_flags,
};
use marta_runtime::{Codelet, CodeletError, MessageError};
use marta_vocab::{JointLimit, OptionalCode};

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

    /// The stage.
    pub fn stage(&self) -> Stage {
        self.cognition.stage()
    }
}

/// What cognition observes in the messages.
pub fn observation<'a>(s: &'a Salience, body: &Body) -> Result<Observation<'a>, MessageError> {
    let winner = (s.flags & salience_flags::WINNER != 0).then_some(WinnerInfo {
        cell: s.winner_cell as usize,
        top_down: s.flags & salience_flags::WINNER_TOP_DOWN != 0,
        color: s.winner_color,
        depth: s.winner_depth,
        moving: s.flags & salience_flags::WINNER_MOVING != 0,
    });
    let emphasis = optional::<Emphasis>(Salience::NAME, "emphasis", s.emphasis)?;
    Ok(Observation {
        salience: &s.salience,
        winner,
        top_down_at_winner: (emphasis.is_some() && winner.is_some())
            .then_some(s.top_down_at_winner),
        fell: body.flags & body_flags::FELL != 0,
        limit: optional::<JointLimit>(Body::NAME, "limit", body.limit)?,
        sighting: crate::Sighting {
            hidden: body.flags & body_flags::PIONEER_HIDDEN != 0,
            in_gaze: body.flags & body_flags::PIONEER_IN_GAZE != 0,
        },
    })
}

/// The step log's sighting flags of a report.
fn sighting_code(r: &crate::StepReport) -> u32 {
    let flag = |on: bool, bit: u32| if on { bit } else { 0 };
    flag(r.reappeared, sighting_flags::REAPPEARED)
        | flag(r.sighting.hidden, sighting_flags::HIDDEN)
        | flag(r.sighting.in_gaze, sighting_flags::IN_GAZE)
}

/// Writes a decision (none once the episode ended) into the command to `sim` and the
/// control to attention; the headers are stamped by the caller.
pub fn write_decision(d: Option<&Decision>, command: &mut Command, control: &mut AttentionControl) {
    command.kind = CommandKind::Step as u32;
    command.seed = 0;
    match d {
        Some(c) => {
            command.action = u32::from(c.action);
            command.yaw_delta = c.yaw_delta;
            command.pitch_delta = c.pitch_delta;
            control.emphasis = Emphasis::code(c.emphasis);
            control.set_goals(&c.goals);
        }
        None => {
            command.action = 0;
            command.yaw_delta = 0.0;
            command.pitch_delta = 0.0;
        }
    }
}

impl Codelet for CognitionCodelet {
    const NAME: &'static str = "cognition";
    type Input<'a> = (&'a Salience, &'a Body);
    type Output<'a> = (&'a mut Command, &'a mut AttentionControl, &'a mut StepLog);

    fn process(
        &mut self,
        (s, body): (&Salience, &Body),
        (command, control, log): (&mut Command, &mut AttentionControl, &mut StepLog),
    ) -> Result<(), CodeletError> {
        s.check_all()?;
        body.check()?;
        let (episode, step) = (s.header.episode, s.header.step);
        // Free-running can drop the message that began an episode: a new episode
        // number begins it as well.
        if s.header.begins_episode() || episode != self.episode {
            self.episode = episode;
            let seed = episode_seed(self.run_seed, self.cognition.stage(), episode);
            self.cognition.begin_episode(episode, self.episodes, seed);
        }
        let obs = observation(s, body)?;
        let actions = self.cognition.actions() as u32;
        let r = self.cognition.step(&obs);
        log.state = r.state;
        log.new_row = u32::from(r.new_row);
        log.sighting = sighting_code(r);
        log.reward = r.reward.to_array();
        log.epsilon = r.epsilon;
        log.curiosity = r.curiosity;
        log.end = EpisodeEnd::code(r.end);
        log.actions = actions;
        log.q_values = r.q_values;
        log.choice = Choice::code(r.choice);
        log.action = r.command.map_or(0, |c| u32::from(c.action));
        write_decision(r.command.as_ref(), command, control);
        log.limit = body.limit;
        log.emphasis = Emphasis::code(self.cognition.emphasis());
        log.set_goals(&self.cognition.goals());
        command.stamp(episode, step);
        control.stamp(episode, step);
        log.stamp(episode, step);
        Ok(())
    }
}
