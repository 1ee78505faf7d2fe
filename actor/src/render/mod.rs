//! Episodes as an animated GIF: the side view in the path's plane (`actor
//! eval --render FILE.gif`, and the `plots/final.gif` a training run ends with).
//!
//! - [`projection`]: the view (look along the path plane's normal: (s, z) in
//!   metres, s = the plane's horizontal axis, world y in the fixed scene) and
//!   shape outlines (convex hulls of projected corners);
//! - [`snapshot`]: what one frame shows, read from the live scene: every
//!   collider (the URDFs' collision boxes and cylinders as rapier built
//!   them, at their simulated poses), the tool point, time and return;
//! - [`draw`]: one frame into RGB pixels (plotters' bitmap backend);
//! - [`encode`]: RGB frames into a GIF with one fixed 32-colour palette,
//!   each frame only the rectangle that changed;
//! - [`palette`]: the colours.
//!
//! A [`Recorder`] watches an evaluation ([`crate::eval::evaluate_observed`])
//! and keeps every frame's snapshot; [`Recording::render`] then draws them
//! all at one scale (fitted to everything every frame shows) and encodes
//! them. Frames: each episode's start (t = 0) and one per control step after
//! it, shown for one control period each; an episode's last frame names its
//! outcome and stays `render.hold_s` longer. Several episodes play one after
//! another in one GIF.

pub mod draw;
pub mod encode;
pub mod palette;
pub mod projection;
pub mod snapshot;

use grasp_protocol::config::RenderConfig;

use crate::env::{Environment, EpisodeEnd, StepOutcome};
use crate::eval::EpisodeObserver;
use draw::{draw_frame, Caption, DrawError, Viewport};
use encode::{EncodeError, GifWriter};
use projection::{PlanePoint, SideView};
use snapshot::{FrameSnapshot, ShapeKind};

/// Points of the drawn parabola.
const PATH_SAMPLES: usize = 64;

/// Rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Nothing was recorded: no episode ran.
    #[error("no episode was recorded: nothing to draw")]
    Empty,
    /// A frame could not be drawn.
    #[error(transparent)]
    Draw(#[from] DrawError),
    /// The GIF could not be encoded.
    #[error(transparent)]
    Encode(#[from] EncodeError),
}

/// One recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecording {
    /// Its index in its seed set.
    pub episode: u64,
    /// Its seed.
    pub seed: u64,
    /// The planned parabola in its view ((s, z), m).
    pub path: Vec<PlanePoint>,
    /// Its start (t = 0) and the frame after each control step.
    pub frames: Vec<FrameSnapshot>,
    /// How it ended; `None` if the recording stopped before its end.
    pub end: Option<EpisodeEnd>,
}

/// Every frame of the recorded episodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// The episodes, in the order they ran.
    pub episodes: Vec<EpisodeRecording>,
}

/// An encoded animation.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    /// The GIF file's bytes.
    pub gif: Vec<u8>,
    /// Frames in it.
    pub frames: u32,
    /// Episodes in it.
    pub episodes: usize,
}

/// Records the frames of the episodes of an evaluation it observes.
#[derive(Debug, Default)]
pub struct Recorder {
    recording: Recording,
    view: Option<SideView>,
}

impl Recorder {
    /// An empty recorder.
    pub fn new() -> Self {
        Self::default()
    }

    /// What was recorded so far.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    /// What was recorded.
    pub fn into_recording(self) -> Recording {
        self.recording
    }
}

impl EpisodeObserver for Recorder {
    fn episode_started(&mut self, episode: u64, seed: u64, env: &Environment) -> std::io::Result<()> {
        let view = SideView::of(env.path());
        self.recording.episodes.push(EpisodeRecording {
            episode,
            seed,
            path: view.path_polyline(PATH_SAMPLES),
            frames: vec![FrameSnapshot::take(env, &view, 0.0)],
            end: None,
        });
        self.view = Some(view);
        Ok(())
    }

    fn step(
        &mut self,
        _episode: u64,
        _seed: u64,
        env: &Environment,
        outcome: &StepOutcome,
        episode_return: f64,
    ) -> std::io::Result<()> {
        let (Some(view), Some(current)) = (&self.view, self.recording.episodes.last_mut()) else {
            return Ok(());
        };
        current.frames.push(FrameSnapshot::take(env, view, episode_return));
        if outcome.end.is_some() {
            current.end = outcome.end.clone();
        }
        Ok(())
    }
}

/// How an episode's end reads on its last frame, and whether it was a success.
pub fn outcome_label(end: &EpisodeEnd) -> (&'static str, bool) {
    match end {
        EpisodeEnd::Success => ("success", true),
        EpisodeEnd::Fell => ("fell", false),
        EpisodeEnd::TimeLimit => ("time limit", false),
        EpisodeEnd::PhysicsBlowUp { .. } => ("physics blow-up", false),
        EpisodeEnd::InvalidAction => ("invalid action", false),
    }
}

impl Recording {
    /// Frames the animation will have: every episode's start and steps.
    pub fn frames(&self) -> usize {
        self.episodes.iter().map(|e| e.frames.len()).sum()
    }

    /// The box in the view's plane that holds everything any frame shows
    /// but the desk (whose slab reaches far beyond the scene): ((s_min,
    /// s_max), (z_min, z_max)) in metres, `margin_m` added on every side.
    pub fn extent(&self, margin_m: f64) -> Option<((f64, f64), (f64, f64))> {
        let mut s = (f64::INFINITY, f64::NEG_INFINITY);
        let mut z = s;
        let mut add = |p: &PlanePoint| {
            s = (s.0.min(p[0]), s.1.max(p[0]));
            z = (z.0.min(p[1]), z.1.max(p[1]));
        };
        for e in &self.episodes {
            e.path.iter().for_each(&mut add);
            for f in &e.frames {
                add(&f.tool_point);
                for shape in f.shapes.iter().filter(|s| s.kind != ShapeKind::Desk) {
                    shape.outline.iter().for_each(&mut add);
                }
            }
        }
        s.0.is_finite().then_some(((s.0 - margin_m, s.1 + margin_m), (z.0 - margin_m, z.1 + margin_m)))
    }

    /// The last frame of the last episode as RGB pixels (row-major, 3 bytes
    /// a pixel, `config`'s size), at the scale that fits everything recorded
    /// so far (what a Gymnasium environment's `render()` returns).
    pub fn draw_last_frame(&self, config: &RenderConfig) -> Result<Vec<u8>, RenderError> {
        let (s, z) = self.extent(config.margin_m).ok_or(RenderError::Empty)?;
        let episode = self.episodes.last().ok_or(RenderError::Empty)?;
        let frame = episode.frames.last().ok_or(RenderError::Empty)?;
        let (w, h) = (config.width_px as u32, config.height_px as u32);
        let view = Viewport::fit(w, h, s, z);
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        let trace: Vec<PlanePoint> = episode.frames.iter().map(|f| f.tool_point).collect();
        let n = self.episodes.len();
        let caption = Caption {
            time_s: frame.time_s,
            episode_return: frame.episode_return,
            episode: (n, n),
            seed: episode.seed,
            outcome: episode.end.as_ref().map(outcome_label),
        };
        draw_frame(&mut rgb, &view, &frame.shapes, &episode.path, &trace, &caption)?;
        Ok(rgb)
    }

    /// Draws every frame at one scale and encodes the GIF: each frame shown
    /// for `control_period_s` (rounded to the GIF's 10 ms), each episode's
    /// last one `config.hold_s` longer.
    pub fn render(&self, config: &RenderConfig, control_period_s: f64) -> Result<Animation, RenderError> {
        let (s, z) = self.extent(config.margin_m).ok_or(RenderError::Empty)?;
        let (w, h) = (config.width_px as u32, config.height_px as u32);
        let view = Viewport::fit(w, h, s, z);
        let mut gif = GifWriter::new(w as u16, h as u16)?;
        let mut rgb = vec![0u8; 3 * w as usize * h as usize];
        let step_cs = centiseconds(control_period_s);
        let hold_cs = centiseconds(control_period_s + config.hold_s);
        let n = self.episodes.len();
        for (k, episode) in self.episodes.iter().enumerate() {
            let mut trace: Vec<PlanePoint> = Vec::with_capacity(episode.frames.len());
            for (i, frame) in episode.frames.iter().enumerate() {
                trace.push(frame.tool_point);
                let last = i + 1 == episode.frames.len();
                let caption = Caption {
                    time_s: frame.time_s,
                    episode_return: frame.episode_return,
                    episode: (k + 1, n),
                    seed: episode.seed,
                    outcome: if last { episode.end.as_ref().map(outcome_label) } else { None },
                };
                draw_frame(&mut rgb, &view, &frame.shapes, &episode.path, &trace, &caption)?;
                gif.push(&rgb, if last { hold_cs } else { step_cs })?;
            }
        }
        let frames = gif.frames();
        Ok(Animation { gif: gif.finish()?, frames, episodes: n })
    }
}

/// `seconds` in the GIF's delay unit (10 ms), at least 1.
fn centiseconds(seconds: f64) -> u16 {
    (seconds * 100.0).round().clamp(1.0, f64::from(u16::MAX)) as u16
}
