//! Recorded transitions: what `actor run --record FILE` writes and
//! `actor replay --recording FILE` reads.
//!
//! # The file
//! - 16 bytes of magic, [`MAGIC`] (format version in its last byte);
//! - frames, each a little-endian `u32` length and that many bytes of
//!   postcard: first one [`RecordingHeader`], then one [`RecordedFragment`]
//!   per batch the actor made, in order. Each fragment is written and
//!   flushed when its batch is made, so a killed actor leaves at most its
//!   last frame cut short; [`Recording::load`] drops that frame, counts it,
//!   and keeps every whole one.
//!
//! The steps are the actor's own consecutive control steps (episodes run
//! on across fragments), so a replay of them keeps every bootstrap of the
//! original: a step's next observation is the next step's observation, or
//! its truncation's, or nothing after a terminal step.

use std::io::Write;
use std::path::{Path, PathBuf};

use grasp_protocol::config::{Config, ACTION_DIM, PRIVILEGED_DIM};
use grasp_protocol::evaluation::EpisodeOutcome;
use grasp_protocol::transport::protocol_fingerprint;
use serde::{Deserialize, Serialize};

/// The file's first bytes; the last one is the format version.
pub const MAGIC: [u8; 16] = *b"grasp-recording1";

/// Bytes a frame may hold at most (a fragment of 4,096 steps of the widest
/// observation is about 600 kB): a longer length is a corrupt file, not a
/// request to allocate gigabytes.
const MAX_FRAME_BYTES: usize = 64 << 20;

/// What the recording was made with; a replay must use the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingHeader {
    /// `grasp_protocol::transport::protocol_fingerprint` of the recording
    /// actor's observation preset: message layouts, dimensions, preset.
    pub fingerprint: u64,
    /// The preset's observation dimension.
    pub observation_dim: u32,
    /// The observation preset's name.
    pub preset: String,
}

impl RecordingHeader {
    /// The header for recordings made under `config`.
    pub fn of(config: &Config) -> Self {
        let preset = config.observation.preset;
        Self {
            fingerprint: protocol_fingerprint(preset),
            observation_dim: preset.dim() as u32,
            preset: preset.name().to_owned(),
        }
    }
}

/// How an episode that ended at a recorded step went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecordedEpisode {
    /// Its undiscounted return (reward units).
    pub episode_return: f64,
    /// Its length (control steps).
    pub length_steps: u64,
    /// How it ended.
    pub outcome: EpisodeOutcome,
}

/// How a recorded step ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RecordedEnd {
    /// The episode went on.
    Continues,
    /// The episode ended in a terminal state.
    Terminal(RecordedEpisode),
    /// The time limit cut it off; `next_observation` is where the step led.
    Truncated {
        /// The observation after the step (the preset's dimension).
        next_observation: Vec<f32>,
        /// The episode.
        episode: RecordedEpisode,
    },
}

impl RecordedEnd {
    /// The episode that ended here, if one did.
    pub fn episode(&self) -> Option<&RecordedEpisode> {
        match self {
            Self::Continues => None,
            Self::Terminal(e) | Self::Truncated { episode: e, .. } => Some(e),
        }
    }
}

/// One control step, as the actor pushed it into its batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedStep {
    /// The observation the action was chosen from (the preset's dimension).
    pub observation: Vec<f32>,
    /// What only the learner's value network sees.
    pub privileged: [f32; PRIVILEGED_DIM],
    /// The unclipped Gaussian sample (policy units).
    pub action: [f32; ACTION_DIM],
    /// Its log-probability under the weights that chose it.
    pub log_prob: f32,
    /// The step's reward.
    pub reward: f32,
    /// How the step ended.
    pub end: RecordedEnd,
}

/// The steps of one batch, in order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RecordedFragment {
    /// Its steps.
    pub steps: Vec<RecordedStep>,
}

/// Writing or reading a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, written or read.
    #[error("recording {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a recording of this format.
    #[error("{path} is not a grasp recording of format {version} (its first bytes differ); record it again with `actor run --record`", version = char::from(MAGIC[15]))]
    NotARecording {
        /// The file.
        path: PathBuf,
    },
    /// A whole frame does not decode: the file is corrupt there.
    #[error("recording {path}: frame {frame} at byte {offset} is corrupt ({message}); record it again")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// 0-based frame (0 is the header).
        frame: usize,
        /// Byte offset of its length prefix.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// The recording was made with another observation preset or build.
    #[error(
        "recording {path} was made with observation preset {recorded} (protocol fingerprint {recorded_fingerprint:016x}), \
         this config's is {preset} ({fingerprint:016x}); replay it with the config it was recorded with, or record again"
    )]
    Preset {
        /// The file.
        path: PathBuf,
        /// Its preset.
        recorded: String,
        /// Its fingerprint.
        recorded_fingerprint: u64,
        /// This config's preset.
        preset: String,
        /// This config's fingerprint.
        fingerprint: u64,
    },
    /// A step does not fit the recording's own layout.
    #[error("recording {path}: step {step} has an observation of {got} entries, the preset has {dim}")]
    StepDim {
        /// The file.
        path: PathBuf,
        /// 0-based step.
        step: usize,
        /// Its entries.
        got: usize,
        /// The preset's dimension.
        dim: usize,
    },
    /// No episode ends in it, so nothing can be replayed in a loop.
    #[error(
        "recording {path} holds {steps} steps and no finished episode; record longer (at least one whole episode, \
         episode.max_steps control steps)"
    )]
    NoEpisode {
        /// The file.
        path: PathBuf,
        /// Its steps.
        steps: usize,
    },
}

/// Appends fragments to a recording file.
#[derive(Debug)]
pub struct RecordingWriter {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    fragments: u64,
}

impl RecordingWriter {
    /// Creates (or truncates) `path` and writes the magic and the header for `config`.
    pub fn create(path: &Path, config: &Config) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io { path: path.to_owned(), source };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut writer = Self { path: path.to_owned(), file: std::io::BufWriter::new(file), fragments: 0 };
        writer.file.write_all(&MAGIC).map_err(io)?;
        writer.write_frame(&RecordingHeader::of(config))?;
        Ok(writer)
    }

    /// Appends one fragment and flushes it to the file.
    pub fn append(&mut self, fragment: &RecordedFragment) -> Result<(), RecordingError> {
        self.write_frame(fragment)?;
        self.fragments += 1;
        Ok(())
    }

    /// Fragments written so far.
    pub fn fragments(&self) -> u64 {
        self.fragments
    }

    fn write_frame(&mut self, value: &impl Serialize) -> Result<(), RecordingError> {
        let bytes = postcard::to_stdvec(value).expect("recorded values serialise");
        let io = |source| RecordingError::Io { path: self.path.clone(), source };
        let len = u32::try_from(bytes.len()).expect("a frame is far below 4 GiB");
        self.file.write_all(&len.to_le_bytes()).map_err(io)?;
        self.file.write_all(&bytes).map_err(io)?;
        self.file.flush().map_err(io)
    }
}

/// A recording read back, ready to replay in a loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// What it was made with.
    pub header: RecordingHeader,
    /// Its steps, in order, up to and with the last one that ends an
    /// episode (the rest is dropped: a replay loops back to the first step,
    /// which starts an episode).
    pub steps: Vec<RecordedStep>,
    /// Indices into `steps` where an episode starts (the first is 0).
    pub episode_starts: Vec<usize>,
    /// The episodes that ended in it, in order.
    pub episodes: Vec<RecordedEpisode>,
    /// Fragments read.
    pub fragments: usize,
    /// Steps after the last finished episode, dropped.
    pub steps_dropped: usize,
    /// A last frame cut short (the recording actor was killed while
    /// writing it): dropped, the whole ones kept.
    pub cut_frame: bool,
}

impl Recording {
    /// Reads `path` and checks it against `config`'s observation preset.
    pub fn load(path: &Path, config: &Config) -> Result<Self, RecordingError> {
        let bytes = std::fs::read(path).map_err(|source| RecordingError::Io { path: path.to_owned(), source })?;
        Self::from_bytes(&bytes, path, config)
    }

    /// Parses the bytes of a recording; `path` names it in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path, config: &Config) -> Result<Self, RecordingError> {
        if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
            return Err(RecordingError::NotARecording { path: path.to_owned() });
        }
        let corrupt =
            |frame, offset, message: String| RecordingError::Corrupt { path: path.to_owned(), frame, offset, message };
        let mut frames = Vec::new();
        let mut at = MAGIC.len();
        let mut cut_frame = false;
        while at < bytes.len() {
            let Some(len) = bytes.get(at..at + 4) else {
                cut_frame = true;
                break;
            };
            let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
            if len > MAX_FRAME_BYTES {
                return Err(corrupt(frames.len(), at, format!("a length of {len} bytes")));
            }
            let Some(frame) = bytes.get(at + 4..at + 4 + len) else {
                cut_frame = true;
                break;
            };
            frames.push((at, frame));
            at += 4 + len;
        }
        let Some(&(offset, first)) = frames.first() else {
            return Err(corrupt(0, MAGIC.len(), "no header".into()));
        };
        let header: RecordingHeader = postcard::from_bytes(first).map_err(|e| corrupt(0, offset, e.to_string()))?;
        let expected = RecordingHeader::of(config);
        if header.fingerprint != expected.fingerprint {
            return Err(RecordingError::Preset {
                path: path.to_owned(),
                recorded: header.preset,
                recorded_fingerprint: header.fingerprint,
                preset: expected.preset,
                fingerprint: expected.fingerprint,
            });
        }
        let dim = header.observation_dim as usize;
        let mut steps = Vec::new();
        for (i, &(offset, frame)) in frames.iter().enumerate().skip(1) {
            let fragment: RecordedFragment =
                postcard::from_bytes(frame).map_err(|e| corrupt(i, offset, e.to_string()))?;
            steps.extend(fragment.steps);
        }
        let fragments = frames.len() - 1;
        for (step, s) in steps.iter().enumerate() {
            let next = match &s.end {
                RecordedEnd::Truncated { next_observation, .. } => next_observation.len(),
                _ => dim,
            };
            for got in [s.observation.len(), next] {
                if got != dim {
                    return Err(RecordingError::StepDim { path: path.to_owned(), step, got, dim });
                }
            }
        }
        let Some(last_end) = steps.iter().rposition(|s| s.end.episode().is_some()) else {
            return Err(RecordingError::NoEpisode { path: path.to_owned(), steps: steps.len() });
        };
        let steps_dropped = steps.len() - (last_end + 1);
        steps.truncate(last_end + 1);
        let mut episode_starts = vec![0];
        let mut episodes = Vec::new();
        for (i, s) in steps.iter().enumerate() {
            if let Some(e) = s.end.episode() {
                episodes.push(*e);
                if i + 1 < steps.len() {
                    episode_starts.push(i + 1);
                }
            }
        }
        Ok(Self { header, steps, episode_starts, episodes, fragments, steps_dropped, cut_frame })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> Config {
        Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/fast.toml")).unwrap()
    }

    fn step(dim: usize, value: f32, end: RecordedEnd) -> RecordedStep {
        RecordedStep {
            observation: vec![value; dim],
            privileged: [0.0; PRIVILEGED_DIM],
            action: [value, -value],
            log_prob: -1.0,
            reward: value,
            end,
        }
    }

    fn episode(outcome: EpisodeOutcome) -> RecordedEpisode {
        RecordedEpisode { episode_return: 1.5, length_steps: 2, outcome }
    }

    /// Two fragments: an episode of 2 steps (success), one of 2 (truncated), a step of a third.
    fn recorded(path: &Path, config: &Config) -> Vec<u8> {
        let dim = config.observation.preset.dim();
        let mut w = RecordingWriter::create(path, config).unwrap();
        w.append(&RecordedFragment {
            steps: vec![
                step(dim, 1.0, RecordedEnd::Continues),
                step(dim, 2.0, RecordedEnd::Terminal(episode(EpisodeOutcome::Success))),
                step(dim, 3.0, RecordedEnd::Continues),
            ],
        })
        .unwrap();
        w.append(&RecordedFragment {
            steps: vec![
                step(
                    dim,
                    4.0,
                    RecordedEnd::Truncated {
                        next_observation: vec![4.5; dim],
                        episode: episode(EpisodeOutcome::TimeLimit),
                    },
                ),
                step(dim, 5.0, RecordedEnd::Continues),
            ],
        })
        .unwrap();
        assert_eq!(w.fragments(), 2);
        drop(w);
        std::fs::read(path).unwrap()
    }

    #[test]
    fn a_recording_reads_back_up_to_its_last_finished_episode() {
        let (dir, config) = (tempfile::tempdir().unwrap(), config());
        let path = dir.path().join("r.rec");
        recorded(&path, &config);
        let r = Recording::load(&path, &config).unwrap();
        assert_eq!((r.fragments, r.steps.len(), r.steps_dropped, r.cut_frame), (2, 4, 1, false));
        assert_eq!(r.episode_starts, vec![0, 2]);
        let outcomes: Vec<_> = r.episodes.iter().map(|e| e.outcome).collect();
        assert_eq!(outcomes, vec![EpisodeOutcome::Success, EpisodeOutcome::TimeLimit]);
        assert_eq!(r.steps[3].observation[0], 4.0);
    }

    #[test]
    fn a_frame_cut_by_a_kill_is_dropped_and_the_whole_ones_kept() {
        let (dir, config) = (tempfile::tempdir().unwrap(), config());
        let path = dir.path().join("r.rec");
        let bytes = recorded(&path, &config);
        // Cut inside the second fragment: the first still replays.
        let r = Recording::from_bytes(&bytes[..bytes.len() - 7], &path, &config).unwrap();
        assert_eq!((r.fragments, r.steps.len(), r.steps_dropped, r.cut_frame), (1, 2, 1, true));
        // Cut inside the first fragment: no finished episode is left.
        let header_end = MAGIC.len() + 4 + postcard::to_stdvec(&RecordingHeader::of(&config)).unwrap().len();
        let err = Recording::from_bytes(&bytes[..header_end + 10], &path, &config).unwrap_err();
        assert!(matches!(err, RecordingError::NoEpisode { steps: 0, .. }), "{err}");
    }

    #[test]
    fn a_foreign_corrupt_or_other_preset_file_is_refused_for_its_cause() {
        let (dir, config) = (tempfile::tempdir().unwrap(), config());
        let path = dir.path().join("r.rec");
        let bytes = recorded(&path, &config);
        let err = Recording::from_bytes(b"{\"not\": \"a recording\"}", &path, &config).unwrap_err();
        assert!(matches!(err, RecordingError::NotARecording { .. }), "{err}");
        assert!(err.to_string().contains("actor run --record"), "{err}");
        // A length prefix that runs wild.
        let mut wild = bytes.clone();
        wild[MAGIC.len()..MAGIC.len() + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let err = Recording::from_bytes(&wild, &path, &config).unwrap_err();
        assert!(matches!(err, RecordingError::Corrupt { frame: 0, .. }), "{err}");
        // Garbage inside a whole frame of the first fragment.
        let mut garbled = bytes.clone();
        let header_end = MAGIC.len() + 4 + postcard::to_stdvec(&RecordingHeader::of(&config)).unwrap().len();
        garbled[header_end + 4..header_end + 12].fill(0xff);
        let err = Recording::from_bytes(&garbled, &path, &config).unwrap_err();
        assert!(matches!(err, RecordingError::Corrupt { frame: 1, .. }), "{err}");
        // Another preset.
        let report = Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/config/robust.toml")).unwrap();
        let err = Recording::from_bytes(&bytes, &path, &report).unwrap_err();
        assert!(matches!(err, RecordingError::Preset { .. }), "{err}");
        assert!(err.to_string().contains("replay it with the config it was recorded with"), "{err}");
    }
}
