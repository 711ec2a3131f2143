//! `marta replay`: what a recording holds, and the check that a recording equals its
//! re-simulation: the episode is run again from the seed, configuration and memory
//! stored in the file, and every recorded step must match bit for bit. Its pictures
//! are `presenting::replay`'s.

use crate::store::InputError;
use crate::store::Result;
use crate::store::config::StageConfig;
use marta_cognition::Memory;
use marta_cognition::Mode;
use marta_record::channels::{self, FrameData};
use marta_record::{ReadError, RecordedStep, Recording};
use marta_vocab::Part;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Opens a recording; a missing, empty, truncated or foreign file is bad input.
pub fn open(path: &Path) -> Result<Recording> {
    Recording::open(path).map_err(crate::store::AppError::bad_input)
}

/// A recording that cannot be read, as bad input.
pub fn bad(e: ReadError) -> crate::store::AppError {
    crate::store::AppError::bad_input(e)
}

/// The stage configuration stored in the recording.
pub fn config(rec: &Recording) -> Result<StageConfig> {
    let text = String::from_utf8(rec.attachment("config.toml").map_err(bad)?).map_err(|_| {
        InputError(format!(
            "{}: config.toml is not UTF-8",
            rec.path().display()
        ))
    })?;
    let label = PathBuf::from(format!("{}#config.toml", rec.path().display()));
    Ok(StageConfig::from_toml(&text, &label)?)
}

/// The summary: channels with their counts and schemas, the time range, the episode
/// and its metrics.
pub fn summary(rec: &Recording) -> Result<String> {
    let meta = rec.metadata("marta").map_err(bad)?;
    let end = rec.metadata("marta.end").unwrap_or_default();
    let get = |m: &std::collections::BTreeMap<String, String>, k: &str| {
        m.get(k).cloned().unwrap_or_default()
    };
    let mut out = String::new();
    writeln!(out, "{} ({} bytes)", rec.path().display(), rec.len())?;
    writeln!(
        out,
        "stage {}, episode {} of {}, run seed {}, world seed {}, {} transport",
        get(&meta, "stage"),
        get(&meta, "episode"),
        get(&meta, "episodes"),
        get(&meta, "run_seed"),
        get(&meta, "world_seed"),
        get(&meta, "transport"),
    )?;
    match rec.render_identity().map_err(bad)? {
        Some(id) => writeln!(out, "rendered with {id}")?,
        None => writeln!(out, "rendered with an unrecorded backend (an older file)")?,
    }
    writeln!(
        out,
        "recorded steps {}, dropped {}, complete {}; {} chunks of {} bytes",
        get(&end, "steps"),
        get(&end, "dropped"),
        get(&end, "complete"),
        get(&meta, "compression"),
        get(&meta, "chunk_size"),
    )?;
    if let Some((a, b)) = rec.time_range() {
        writeln!(
            out,
            "time {:.1} s to {:.1} s (simulation time)",
            a as f64 / 1e9,
            b as f64 / 1e9
        )?;
    }
    writeln!(out, "{:<30} {:>8}  schema", "channel", "messages")?;
    for c in rec.channels() {
        writeln!(
            out,
            "{:<30} {:>8}  {} ({})",
            c.topic, c.messages, c.schema, c.encoding
        )?;
    }
    if let Some(e) = rec.episode().map_err(bad)? {
        writeln!(
            out,
            "episode {}: {} steps, reward {}, {} new rows ({} in all), ε {:.4}, end {}{}",
            e.episode,
            e.steps,
            e.reward,
            e.new_rows,
            e.rows_total,
            e.epsilon,
            e.end,
            if e.limit.is_empty() {
                String::new()
            } else {
                format!(" ({})", e.limit)
            },
        )?;
        writeln!(
            out,
            "choices: explore {:.4}, exploit {:.4}, curious {:.4}; reward terms: {}",
            e.explore,
            e.exploit,
            e.curious,
            reward_terms(&e)
        )?;
    }
    Ok(out)
}

/// "new row 1, motor 2, …": the episode's reward by part, labelled.
fn reward_terms(e: &marta_record::proto::AgentEpisode) -> String {
    let stage = u8::try_from(e.stage)
        .ok()
        .and_then(|s| marta_vocab::Stage::try_from(s).ok())
        .unwrap_or(marta_vocab::Stage::One);
    let terms: Vec<String> = Part::ALL
        .iter()
        .filter(|p| p.term().paid_in(stage))
        .map(|p| format!("{} {}", p.label(), e.float(p.column()).unwrap_or_default()))
        .collect();
    terms.join(", ")
}

/// How a re-simulation compared with the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Steps compared.
    pub steps: usize,
    /// The first step that differs, and how.
    pub mismatch: Option<(u32, String)>,
    /// The renderer backend and adapter that re-rendered the episode.
    pub renderer: String,
}

/// What the re-simulation gave at one step.
struct Resimulated {
    step: Vec<u8>,
    rgb: Vec<u8>,
}

/// The stage configuration to re-simulate the recording with: its own, pinned to the
/// renderer that recorded it (refused, naming both backends, when another one is asked
/// for or it is missing here). A file recorded before the renderer was stored is
/// re-simulated on whatever is asked for.
pub fn resim_config(rec: &Recording) -> Result<StageConfig> {
    let mut cfg = config(rec)?;
    if let Some(id) = rec.render_identity().map_err(bad)? {
        cfg.render.pin = Some(id.choose(&cfg.render, rec.path())?);
    }
    Ok(cfg)
}

/// Re-simulates the recorded episode from its seed, configuration and memory (or
/// `memory`, a `.qmem` file to use instead), on the renderer that recorded it, and
/// compares every recorded step.
pub fn verify(rec: &Recording, memory: Option<&Path>) -> Result<Verdict> {
    let cfg = resim_config(rec)?;
    let episode: u32 = rec.meta("episode").map_err(bad)?;
    let world_seed: u64 = rec.meta("world_seed").map_err(bad)?;
    let start = match memory {
        Some(p) => {
            Memory::load_for_stage(p, cfg.stage).map_err(crate::store::AppError::bad_input)?
        }
        None => {
            let bytes = rec.attachment("memory.qmem").map_err(bad)?;
            let label = PathBuf::from(format!("{}#memory.qmem", rec.path().display()));
            Memory::from_bytes(&bytes, &label).map_err(crate::store::AppError::bad_input)?
        }
    };
    let mut agent = crate::hosting::agent::inproc_agent(&cfg, start, Mode::Train)?;
    let stage = u32::from(cfg.stage.number());
    let mut again = Vec::new();
    agent.run_episode(episode, world_seed, |log, f, _| {
        again.push(Resimulated {
            step: channels::agent_step(stage, log).to_bytes(),
            rgb: FrameData::from_frame(f).rgb,
        });
    })?;
    let recorded = rec.steps().map_err(bad)?;
    Ok(Verdict {
        renderer: crate::hosting::registry::renderer(&agent)?
            .identity()
            .to_string(),
        ..compare(&recorded, &again)
    })
}

fn compare(recorded: &[RecordedStep], again: &[Resimulated]) -> Verdict {
    for r in recorded {
        let k = r.step.step;
        let Some(a) = again.get(k as usize) else {
            let why = format!("the re-simulated episode ended after {} steps", again.len());
            return Verdict {
                steps: recorded.len(),
                mismatch: Some((k, why)),
                renderer: String::new(),
            };
        };
        if a.step != r.step_bytes {
            let other = marta_record::proto::AgentStep::from_bytes(&a.step).unwrap_or_default();
            let why = describe_difference(&r.step, &other);
            return Verdict {
                steps: recorded.len(),
                mismatch: Some((k, why)),
                renderer: String::new(),
            };
        }
        if let Some(f) = &r.frame
            && f.rgb != a.rgb
        {
            let why = "/camera/rgb differs from the re-rendered frame".to_string();
            return Verdict {
                steps: recorded.len(),
                mismatch: Some((k, why)),
                renderer: String::new(),
            };
        }
    }
    Verdict {
        steps: recorded.len(),
        mismatch: None,
        renderer: String::new(),
    }
}

/// The first field of `/agent/step` that differs.
fn describe_difference(
    rec: &marta_record::proto::AgentStep,
    sim: &marta_record::proto::AgentStep,
) -> String {
    let fields: [(&str, String, String); 8] = [
        ("state", rec.state.to_string(), sim.state.to_string()),
        ("action", rec.action.to_string(), sim.action.to_string()),
        ("choice", rec.choice.clone(), sim.choice.clone()),
        ("new_row", rec.new_row.to_string(), sim.new_row.to_string()),
        (
            "q_values",
            format!("{:?}", rec.q_values),
            format!("{:?}", sim.q_values),
        ),
        (
            "reward",
            format!("{:?}", rec.reward),
            format!("{:?}", sim.reward),
        ),
        ("epsilon", rec.epsilon.to_string(), sim.epsilon.to_string()),
        ("end", rec.end.clone(), sim.end.clone()),
    ];
    fields
        .into_iter()
        .find(|(_, a, b)| a != b)
        .map_or("/agent/step bytes differ".into(), |(name, a, b)| {
            format!("/agent/step {name}: recorded {a}, re-simulated {b}")
        })
}

#[cfg(test)]
mod tests {
    use super::reward_terms;
    use marta_record::proto::AgentEpisode;

    #[test]
    fn the_summary_labels_each_part_of_the_reward_as_before() {
        let e = AgentEpisode {
            r_new_row: 1.0,
            r_motor: 2.0,
            r_virtual: 3.0,
            r_top_down: 4.0,
            r_curiosity: 0.5,
            r_penalty: -10.0,
            r_bonus: 0.25,
            ..AgentEpisode::default()
        };
        assert_eq!(
            reward_terms(&e),
            "new row 1, motor 2, virtual 3, top-down 4, curiosity 0.5, penalty -10, bonus 0.25"
        );
    }
}
