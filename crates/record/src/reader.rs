//! Reading a recording back: its summary (channels, counts, time range), metadata and
//! attachments, and its steps decoded into the messages the actors exchanged.

use crate::channels::{self, FrameData};
use crate::proto::{AgentEpisode, AgentStep};
use foxglove::schemas::{FrameTransforms, ImageAnnotations, RawImage};
use marta_runtime::Message as _;
use marta_runtime::messages::{CELLS, MAX_PIXELS, Phase, Salience, salience_flags};
use marta_sim::math::{Pose, Rot3, Vec3};
use prost::Message as _;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file is empty.
    #[error("{}: the file is empty, not a recording", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file is not MCAP.
    #[error("{}: not an MCAP file (it does not start with the MCAP magic bytes)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file ends early or a record is damaged.
    #[error("{}: truncated or damaged recording: {reason}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        reason: String,
    },
    /// The file is MCAP but not a recording this build can use.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelCount {
    /// Topic.
    pub topic: String,
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages on it.
    pub messages: u64,
}

/// One message as stored: topic, schema name, log time (ns) and bytes.
pub type RawMessage = (String, String, u64, Vec<u8>);

/// One recorded step, decoded.
#[derive(Debug, Clone)]
pub struct RecordedStep {
    /// `/agent/step`.
    pub step: AgentStep,
    /// Its bytes as recorded.
    pub step_bytes: Vec<u8>,
    /// The camera images and the head's state, when recorded.
    pub frame: Option<FrameData>,
    /// The attention maps and the winner, when recorded.
    pub salience: Option<Box<Salience>>,
    /// `/attention/winner`.
    pub winner: Option<ImageAnnotations>,
    /// `/tf`.
    pub tf: Option<FrameTransforms>,
}

/// A recording, read whole and checked: it has its summary, and it is MCAP.
pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: mcap::Summary,
}

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// The longest record a file of `len` bytes may claim. Nothing marta writes comes
/// near [`MAX_RECORD`] (its largest message is one depth image), and a top-level
/// record cannot outgrow the file, so a longer claim is damage, refused before the
/// reader allocates for it.
fn record_limit(len: usize) -> usize {
    len.max(MAX_RECORD)
}

/// The longest record inside a chunk, bytes.
const MAX_RECORD: usize = 64 << 20;
const _: () = assert!(MAX_PIXELS * 4 * 4 < MAX_RECORD);

impl Recording {
    /// Opens `path`; a file that is empty, not MCAP, or unfinished is an error naming
    /// it.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|e| ReadError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::from_bytes(bytes, path)
    }

    /// A recording from its bytes; `path` only labels the errors.
    pub fn from_bytes(bytes: Vec<u8>, path: &Path) -> Result<Self, ReadError> {
        let p = path.to_path_buf();
        if bytes.is_empty() {
            return Err(ReadError::Empty { path: p });
        }
        if !bytes.starts_with(MAGIC) {
            return Err(ReadError::NotMcap { path: p });
        }
        let damaged = |reason: String| ReadError::Damaged {
            path: p.clone(),
            reason,
        };
        if bytes.len() < 2 * MAGIC.len() || !bytes.ends_with(MAGIC) {
            return Err(damaged(
                "it does not end with the MCAP magic bytes (cut short, or still being written)"
                    .into(),
            ));
        }
        if !crate::bounds::file_fits(&bytes, MAGIC.len()) {
            return Err(damaged("a record claims more bytes than it holds".into()));
        }
        let summary = mcap::Summary::read(&bytes)
            .map_err(|e| damaged(e.to_string()))?
            .ok_or_else(|| damaged("it has no summary section".into()))?;
        Ok(Self {
            path: p,
            bytes,
            summary,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its size, bytes.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Whether it has no bytes (never, once opened).
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    fn invalid(&self, reason: impl Into<String>) -> ReadError {
        ReadError::Invalid {
            path: self.path.clone(),
            reason: reason.into(),
        }
    }

    fn damaged(&self, e: mcap::McapError) -> ReadError {
        ReadError::Damaged {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// The bytes an index points at, checked to lie in the file: the `mcap` crate
    /// (0.26) adds offset and length unchecked, and a sum that wraps made it slice
    /// backwards and panic.
    fn indexed(&self, offset: u64, length: u64) -> Result<&[u8], ReadError> {
        let range = usize::try_from(offset).ok().and_then(|start| {
            let end = start.checked_add(usize::try_from(length).ok()?)?;
            (end <= self.bytes.len()).then_some(start..end)
        });
        range.map(|r| &self.bytes[r]).ok_or_else(|| {
            self.invalid(format!(
                "an index points outside the file ({offset} + {length})"
            ))
        })
    }

    /// Checks that an index points at a whole record in the file, whose lengths fit.
    fn indexed_record(&self, offset: u64, length: u64) -> Result<(), ReadError> {
        if crate::bounds::record_fits(self.indexed(offset, length)?) {
            Ok(())
        } else {
            Err(self.invalid(format!(
                "the record at {offset} claims more bytes than it holds"
            )))
        }
    }

    /// The metadata record `name` (`marta` at the start, `marta.end` at the end).
    pub fn metadata(&self, name: &str) -> Result<BTreeMap<String, String>, ReadError> {
        let index = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| self.invalid(format!("no `{name}` metadata: not a marta recording")))?;
        self.indexed_record(index.offset, index.length)?;
        let m = mcap::read::metadata(&self.bytes, index).map_err(|e| self.damaged(e))?;
        Ok(m.metadata)
    }

    /// The value of `key` in the `marta` metadata, parsed.
    pub fn meta<T: std::str::FromStr>(&self, key: &str) -> Result<T, ReadError> {
        let m = self.metadata("marta")?;
        m.get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| self.invalid(format!("metadata `marta.{key}` is missing or unreadable")))
    }

    /// The renderer backend and adapter that rendered the episode (`marta.backend`
    /// and `marta.adapter`); `None` for a file recorded before they were stored.
    pub fn render_identity(&self) -> Result<Option<marta_sim::RenderIdentity>, ReadError> {
        let m = self.metadata("marta")?;
        let Some(backend) = m.get("backend") else {
            return Ok(None);
        };
        let adapter = m.get("adapter").map_or("", String::as_str);
        marta_sim::RenderIdentity::from_fields(backend, adapter, &self.path)
            .map(Some)
            .map_err(|e| match e {
                marta_sim::IdentityError::Invalid { reason, .. } => {
                    self.invalid(format!("metadata `marta`: {reason}"))
                }
                e => self.invalid(e.to_string()),
            })
    }

    /// The attachment `name` (`config.toml`, `memory.qmem`).
    pub fn attachment(&self, name: &str) -> Result<Vec<u8>, ReadError> {
        let index = self
            .summary
            .attachment_indexes
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| self.invalid(format!("no attachment `{name}`")))?;
        self.indexed_record(index.offset, index.length)?;
        let a = mcap::read::attachment(&self.bytes, index).map_err(|e| self.damaged(e))?;
        Ok(a.data.into_owned())
    }

    /// Every channel with its message count, by topic.
    pub fn channels(&self) -> Vec<ChannelCount> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut out: Vec<ChannelCount> = self
            .summary
            .channels
            .values()
            .map(|c| ChannelCount {
                topic: c.topic.clone(),
                schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
                encoding: c.message_encoding.clone(),
                messages: counts.get(&c.id).copied().unwrap_or(0),
            })
            .collect();
        out.sort_by(|a, b| a.topic.cmp(&b.topic));
        out
    }

    /// First and last log time, nanoseconds.
    pub fn time_range(&self) -> Option<(u64, u64)> {
        let s = self.summary.stats.as_ref()?;
        (s.message_count > 0).then_some((s.message_start_time, s.message_end_time))
    }

    /// Every message in file order, chunk CRCs checked: (topic, schema, log time,
    /// bytes).
    ///
    /// The reader is driven here rather than through `mcap::MessageStream`, so that
    /// the length a damaged record claims is bounded ([`record_limit`]) before
    /// anything is allocated for it.
    pub fn messages(&self) -> Result<Vec<RawMessage>, ReadError> {
        use mcap::records::Record;
        use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(record_limit(self.bytes.len())),
        );
        let (mut rest, mut out) = (&self.bytes[..], Vec::new());
        let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
        let mut topics: BTreeMap<u16, (String, String)> = BTreeMap::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| self.damaged(e))? {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                LinearReadEvent::Record { data, opcode } => {
                    if !crate::bounds::fits(opcode, data) {
                        return Err(self.invalid(format!(
                            "a record (opcode {opcode:#04x}) in a chunk claims more bytes than it holds"
                        )));
                    }
                    match mcap::parse_record(opcode, data).map_err(|e| self.damaged(e))? {
                        Record::Schema { header, .. } => {
                            schemas.insert(header.id, header.name);
                        }
                        Record::Channel(c) => {
                            let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                            topics.insert(c.id, (c.topic, schema));
                        }
                        Record::Message { header, data } => {
                            let (topic, schema) =
                                topics.get(&header.channel_id).cloned().ok_or_else(|| {
                                    self.invalid(format!(
                                        "a message on channel {} comes before that channel",
                                        header.channel_id
                                    ))
                                })?;
                            out.push((topic, schema, header.log_time, data.into_owned()));
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(out)
    }

    /// The `/agent/episode` message, when the episode ended in the file.
    pub fn episode(&self) -> Result<Option<AgentEpisode>, ReadError> {
        let mut found = None;
        for (topic, _, _, data) in self.messages()? {
            if topic == channels::AGENT_EPISODE {
                found = Some(
                    AgentEpisode::decode(&data[..])
                        .map_err(|e| self.invalid(format!("{topic}: {e}")))?,
                );
            }
        }
        Ok(found)
    }

    /// The recorded steps, in order, each with what was recorded at its time.
    pub fn steps(&self) -> Result<Vec<RecordedStep>, ReadError> {
        let mut by_time: BTreeMap<u64, Parts> = BTreeMap::new();
        for (topic, _, t, data) in self.messages()? {
            let bad = |e: prost::DecodeError| self.invalid(format!("{topic} at {t} ns: {e}"));
            let p = by_time.entry(t).or_default();
            match topic.as_str() {
                channels::AGENT_STEP => {
                    p.step = Some(AgentStep::decode(&data[..]).map_err(bad)?);
                    p.step_bytes = data;
                }
                channels::WINNER => {
                    p.winner = Some(ImageAnnotations::decode(&data[..]).map_err(bad)?)
                }
                channels::TF => p.tf = Some(FrameTransforms::decode(&data[..]).map_err(bad)?),
                channels::SCENE | channels::AGENT_EPISODE => {}
                t if t.starts_with("/camera/") || t.starts_with("/attention/") => {
                    p.images
                        .push((topic.clone(), RawImage::decode(&data[..]).map_err(bad)?));
                }
                _ => {}
            }
        }
        by_time
            .into_values()
            .filter(|p| p.step.is_some())
            .map(|p| p.assemble(self))
            .collect()
    }
}

/// What one log time holds, before it is assembled.
#[derive(Default)]
struct Parts {
    step: Option<AgentStep>,
    step_bytes: Vec<u8>,
    images: Vec<(String, RawImage)>,
    winner: Option<ImageAnnotations>,
    tf: Option<FrameTransforms>,
}

fn floats(img: &RawImage) -> Vec<f32> {
    img.data
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

impl Parts {
    fn assemble(self, rec: &Recording) -> Result<RecordedStep, ReadError> {
        let step = self.step.clone().unwrap_or_default();
        let frame = self.frame(&step, rec)?;
        let salience = self.salience(&step, frame.as_ref());
        Ok(RecordedStep {
            step,
            step_bytes: self.step_bytes,
            frame,
            salience,
            winner: self.winner,
            tf: self.tf,
        })
    }

    fn image(&self, topic: &str) -> Option<&RawImage> {
        self.images.iter().find(|(t, _)| t == topic).map(|(_, i)| i)
    }

    fn frame(&self, step: &AgentStep, rec: &Recording) -> Result<Option<FrameData>, ReadError> {
        let Some(rgb) = self.image(channels::CAMERA_RGB) else {
            return Ok(None);
        };
        let n = rgb.width as usize * rgb.height as usize;
        if rgb.encoding != "rgb8" || rgb.data.len() != 3 * n || n > MAX_PIXELS {
            return Err(rec.invalid(format!(
                "{}: a {}×{} `{}` image of {} bytes",
                channels::CAMERA_RGB,
                rgb.width,
                rgb.height,
                rgb.encoding,
                rgb.data.len()
            )));
        }
        // Depth and ids must be images of the same size, or they are not used.
        let same = |i: &&RawImage| (i.width, i.height) == (rgb.width, rgb.height);
        let depth = self
            .image(channels::CAMERA_DEPTH)
            .filter(same)
            .map(floats)
            .filter(|d| d.len() == n)
            .unwrap_or_default();
        let ids: Vec<u16> = self
            .image(channels::CAMERA_IDS)
            .filter(same)
            .map(|i| {
                i.data
                    .chunks_exact(2)
                    .map(|b| u16::from_le_bytes([b[0], b[1]]))
                    .collect()
            })
            .filter(|d: &Vec<u16>| d.len() == n)
            .unwrap_or_default();
        let mut header: marta_runtime::messages::Header = bytemuck::Zeroable::zeroed();
        header.episode = step.episode;
        header.step = step.step;
        header.phase = if step.step == 0 {
            Phase::Begin
        } else {
            Phase::Step
        } as u32;
        let mut f = FrameData {
            header,
            width: rgb.width,
            height: rgb.height,
            yaw: 0.0,
            pitch: 0.0,
            camera: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            pioneer: [0.0; 3],
            rgb: rgb.data.to_vec(),
            depth,
            ids,
        };
        if let Some(tf) = &self.tf {
            apply_transforms(&mut f, tf);
        }
        Ok(Some(f))
    }

    fn salience(&self, step: &AgentStep, frame: Option<&FrameData>) -> Option<Box<Salience>> {
        let mut s = Salience::boxed();
        let mut any = false;
        let targets: [(&str, &mut [f32; CELLS]); 8] = {
            let Salience {
                salience,
                combined,
                attentional,
                bottom_up,
                top_down,
                ..
            } = &mut *s;
            let [r, g, b, d] = bottom_up;
            [
                (channels::SALIENCE, salience),
                (channels::COMBINED, combined),
                (channels::ATTENTIONAL, attentional),
                (channels::FEATURES[0], r),
                (channels::FEATURES[1], g),
                (channels::FEATURES[2], b),
                (channels::FEATURES[3], d),
                (channels::FEATURES[4], top_down),
            ]
        };
        for (topic, target) in targets {
            if let Some(img) = self.image(topic) {
                let v = floats(img);
                if v.len() == CELLS {
                    target.copy_from_slice(&v);
                    any = true;
                }
            }
        }
        let cell = frame.and_then(|f| annotated_winner(self.winner.as_ref()?, f.width, f.height));
        if let Some(cell) = cell {
            s.flags |= salience_flags::WINNER;
            s.winner_cell = cell;
            s.winner_salience = s.salience[s.winner_cell as usize];
        }
        s.stamp(step.episode, step.step);
        any.then_some(s)
    }
}

/// The winner's cell as annotated (the outline that has a label), given the image
/// size.
pub fn annotated_winner(a: &ImageAnnotations, width: u32, height: u32) -> Option<u32> {
    let p = *a
        .points
        .last()
        .filter(|_| !a.texts.is_empty())?
        .points
        .first()?;
    let col = (p.x / (f64::from(width) / 16.0)).round() as u32;
    let row = (p.y / (f64::from(height) / 16.0)).round() as u32;
    Some(row.min(15) * 16 + col.min(15))
}

fn pose_of(t: &foxglove::schemas::FrameTransform) -> Pose {
    let v = t.translation.unwrap_or_default();
    let q = t.rotation.unwrap_or_default();
    Pose::from_parts(
        Vec3::new(v.x as f32, v.y as f32, v.z as f32),
        Rot3::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32),
    )
}

/// The joint angle of a transform about one axis (`z` for yaw, `y` for pitch).
pub fn joint_angle(t: &foxglove::schemas::FrameTransform, axis: char) -> f64 {
    let q = t.rotation.unwrap_or_default();
    let s = if axis == 'z' { q.z } else { q.y };
    2.0 * s.atan2(q.w)
}

/// The head's joints, the camera pose and the Pioneer from `/tf`.
fn apply_transforms(f: &mut FrameData, tf: &FrameTransforms) {
    let get = |child: &str| tf.transforms.iter().find(|t| t.child_frame_id == child);
    if let Some(t) = get("yaw") {
        f.yaw = joint_angle(t, 'z') as f32;
    }
    if let Some(t) = get("pitch") {
        f.pitch = joint_angle(t, 'y') as f32;
    }
    let chain = ["torso", "yaw", "pitch", "camera"].map(|c| get(c).map(pose_of));
    if let [Some(a), Some(b), Some(c), Some(d)] = chain {
        let cam = a * b * c * d;
        let (t, q) = (cam.translation, cam.rotation);
        f.camera = [t.x, t.y, t.z, q.x, q.y, q.z, q.w];
    }
    if let Some(p) = get("pioneer") {
        let pose = pose_of(p);
        let fwd = pose.rotation * Vec3::X;
        f.pioneer = [pose.translation.x, pose.translation.y, fwd.y.atan2(fwd.x)];
    }
}
