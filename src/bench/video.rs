//! Episode videos for `--record`: the states a [`World`] recorded during an episode, redrawn
//! into an animated GIF, the third-person view beside the wrist camera (scaled up), over a bar
//! coloured by the episode's phase (approach, correction, replay) that fills as it plays.
//!
//! Redrawing happens after the episode, from copies of MuJoCo's state into a scratch `MjData`,
//! so recording never changes what the episode does.

use std::path::Path;
use std::sync::Arc;

use mujoco_rs::prelude::*;

use crate::bench::observe::{EpisodeObserver, EpisodePhase};
use crate::error::{Error, Result};
use crate::sim::camera::Image;
use crate::sim::world::RECORDED_STATE;
use crate::sim::{Camera, World};

/// Frames per second of the videos (and the rate a recording keeps states at).
pub const FPS: f64 = 10.0;
/// Size of the third-person camera that `--record` draws strips and videos with.
pub const THIRD: (usize, usize) = (320, 240);
/// The 64×64 wrist view is drawn this many times larger.
pub const WRIST_SCALE: usize = 3;
/// Height of the phase bar under the views, pixels.
pub const BAR: usize = 8;

/// A phase of an episode: from recorded state `from` on, drawn in `colour`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Index of the first recorded state of the phase.
    pub from: usize,
    /// The bar's colour.
    pub colour: [u8; 3],
}

/// The phase colours.
pub const APPROACH: [u8; 3] = [60, 110, 220];
/// See [`APPROACH`].
pub const CORRECTION: [u8; 3] = [240, 150, 30];
/// See [`APPROACH`].
pub const REPLAY: [u8; 3] = [40, 170, 80];

/// Where `--record DIR` puts an episode's files, without the extension (`.gif`, `.png`):
/// `DIR/TASK/METHOD-sSEED-pPOSE`.
pub fn episode_stem(dir: &Path, task: &str, method_slug: &str, seed: u64, pose: usize) -> std::path::PathBuf {
    dir.join(task).join(format!("{method_slug}-s{seed}-p{pose:03}"))
}

/// Control steps between kept states for [`FPS`] at a world's control rate.
pub fn every(world: &World) -> usize {
    ((1.0 / world.dt()) / FPS).round().max(1.0) as usize
}

/// Draws every state of `states` (recorded by a world of `model`) with the episode's own
/// cameras (`third`, e.g. [`THIRD`] in size, and the square `wrist`, whose colour channels are
/// used) and writes the animated GIF to `path` atomically. Returns the number of frames.
pub fn write_gif(
    path: &Path,
    model: &Arc<MjModel>,
    third: &mut Camera,
    wrist: &mut Camera,
    states: &[Vec<f64>],
    phases: &[Phase],
) -> Result<usize> {
    if states.is_empty() {
        return Err(Error::Invalid(format!("{}: the episode recorded no states", path.display())));
    }
    let mut data = MjData::new(model.clone());
    let ((tw, th), ws) = (third.size(), wrist.size().0 * WRIST_SCALE);
    let (w, h) = (tw + ws, th.max(ws) + BAR);
    let n = states.len();
    // Frames are drawn when the encoder asks for them, so a long episode never holds them all.
    let frame = |i: usize| -> Result<Vec<u8>> {
        data.set_state(&states[i], RECORDED_STATE)
            .map_err(|e| Error::Invalid(format!("recorded state {i} does not fit the model ({e:?})")))?;
        data.forward();
        let t = third.render(&mut data)?;
        let v = wrist.render(&mut data)?;
        let mut img = vec![255u8; w * h * 3];
        let mut put = |x: usize, y: usize, px: &[u8]| img[(y * w + x) * 3..][..3].copy_from_slice(&px[..3]);
        for y in 0..t.height {
            for x in 0..t.width {
                put(x, y, &t.rgb[(y * t.width + x) * 3..]);
            }
        }
        let top = (th.saturating_sub(ws)) / 2;
        for y in 0..ws {
            for x in 0..ws {
                put(tw + x, top + y, &v.rgb[((y / WRIST_SCALE) * v.width + x / WRIST_SCALE) * 3..]);
            }
        }
        // The bar: the episode's phases in their colours up to this frame, light grey after.
        let filled = (w * (i + 1)).div_ceil(n);
        for x in 0..w {
            let c = if x < filled { phase_at(phases, x * n / w) } else { [220; 3] };
            for y in h - BAR..h {
                put(x, y, &c);
            }
        }
        Ok(img)
    };
    let buf = encode_gif(w, h, n, frame).map_err(|e| match e {
        Error::Invalid(m) => Error::Invalid(format!("{}: {m}", path.display())),
        other => other,
    })?;
    crate::files::write_atomic(path, &buf)?;
    Ok(n)
}

/// Palette index that marks "unchanged since the previous frame".
const KEEP: u8 = 255;

/// The 255 colours of a video: the frames' own when they have no more, else learnt from a
/// sample of the frames (NeuQuant).
enum Palette {
    Exact(std::collections::HashMap<[u8; 3], u8>),
    Learnt(color_quant::NeuQuant),
}

impl Palette {
    /// The palette of `sample` (some of the video's frames).
    fn of(sample: &[Vec<u8>]) -> Palette {
        let mut exact = std::collections::HashMap::new();
        for p in sample.iter().flat_map(|f| f.chunks_exact(3)) {
            let n = exact.len();
            exact.entry([p[0], p[1], p[2]]).or_insert(n as u8);
            if exact.len() >= KEEP as usize {
                let px: Vec<u8> =
                    sample.iter().flat_map(|f| f.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255])).collect();
                return Palette::Learnt(color_quant::NeuQuant::new(10, KEEP as usize, &px));
            }
        }
        Palette::Exact(exact)
    }

    /// R, G, B of each of the 256 indices ([`KEEP`] black).
    fn rgb(&self) -> Vec<u8> {
        let mut out = match self {
            Palette::Learnt(nq) => nq.color_map_rgb(),
            Palette::Exact(m) => {
                let mut v = vec![0u8; m.len() * 3];
                for (c, &i) in m {
                    v[i as usize * 3..][..3].copy_from_slice(c);
                }
                v
            }
        };
        out.resize(256 * 3, 0);
        out
    }

    fn index(&self, p: &[u8]) -> u8 {
        match self {
            Palette::Learnt(nq) => nq.index_of(&[p[0], p[1], p[2], 255]) as u8,
            // A colour the sample did not have: the nearest one it had.
            Palette::Exact(m) => m.get(&[p[0], p[1], p[2]]).copied().unwrap_or_else(|| {
                let d = |c: &[u8; 3]| c.iter().zip(p).map(|(a, b)| (*a as i32 - *b as i32).pow(2)).sum::<i32>();
                m.iter().min_by_key(|(c, _)| d(c)).map_or(0, |(_, &i)| i)
            }),
        }
    }
}

/// An animated GIF of `n` RGB frames (`w`×`h`×3 each, `frame(i)` draws frame i) at [`FPS`],
/// looping: one palette ([`Palette`], from 8 frames spread over the video), and every frame
/// after the first stored as the box around what changed, unchanged pixels transparent (the
/// scene's static background costs nothing after the first frame). Frames are drawn one at a
/// time (the sample's twice).
pub fn encode_gif(w: usize, h: usize, n: usize, mut frame: impl FnMut(usize) -> Result<Vec<u8>>) -> Result<Vec<u8>> {
    let stride = n.div_ceil(8).max(1);
    let sample: Vec<Vec<u8>> = (0..n).step_by(stride).map(&mut frame).collect::<Result<_>>()?;
    let palette = Palette::of(&sample);
    drop(sample);
    let rgb = palette.rgb();
    let fail = |e: gif::EncodingError| Error::Invalid(format!("GIF encoding failed: {e}"));
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, w as u16, h as u16, &rgb).map_err(fail)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
        let delay = (100.0 / FPS).round() as u16;
        let mut prev: Option<Vec<u8>> = None;
        for i in 0..n {
            let f = frame(i)?;
            let idx: Vec<u8> = f.chunks_exact(3).map(|p| palette.index(p)).collect();
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            if let Some(p) = &prev {
                for (k, (a, b)) in idx.iter().zip(p).enumerate() {
                    if a != b {
                        let (x, y) = (k % w, k / w);
                        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
                    }
                }
                if x0 >= x1 {
                    // Nothing changed: one kept pixel holds the frame's time.
                    (x0, y0, x1, y1) = (0, 0, 1, 1);
                }
            } else {
                (x0, y0, x1, y1) = (0, 0, w, h);
            }
            let mut buffer = Vec::with_capacity((x1 - x0) * (y1 - y0));
            for y in y0..y1 {
                for x in x0..x1 {
                    let k = y * w + x;
                    let same = prev.as_ref().is_some_and(|p| p[k] == idx[k]);
                    buffer.push(if same { KEEP } else { idx[k] });
                }
            }
            enc.write_frame(&gif::Frame {
                delay,
                dispose: gif::DisposalMethod::Keep,
                transparent: prev.is_some().then_some(KEEP),
                left: x0 as u16,
                top: y0 as u16,
                width: (x1 - x0) as u16,
                height: (y1 - y0) as u16,
                buffer: std::borrow::Cow::Owned(buffer),
                ..gif::Frame::default()
            })
            .map_err(fail)?;
            prev = Some(idx);
        }
    }
    Ok(out)
}

/// The colour of the phase that state `i` belongs to (grey before the first).
fn phase_at(phases: &[Phase], i: usize) -> [u8; 3] {
    phases.iter().rev().find(|p| p.from <= i).map_or([128; 3], |p| p.colour)
}

/// The `--record` observer of one episode: a PNG strip (third-person view above the wrist view at
/// each key moment) and, from the states the world records meanwhile, a GIF, both at `stem`.
/// Its third-person camera is made once per worker and lent to each episode.
pub struct Recorder<'a> {
    stem: std::path::PathBuf,
    third: &'a mut Camera,
    frames: Vec<(String, Image, Image)>,
    phases: Vec<Phase>,
}

impl<'a> Recorder<'a> {
    /// Records into `stem.png` and `stem.gif` with the third-person camera `third`.
    pub fn new(stem: std::path::PathBuf, third: &'a mut Camera) -> Self {
        Recorder { stem, third, frames: Vec::new(), phases: Vec::new() }
    }

    /// The third-person camera a worker lends its recorders.
    pub fn camera(world: &World) -> Result<Camera> {
        Camera::scene(world.model(), &world.arm, THIRD.0, THIRD.1)
    }

    fn snap(&mut self, world: &mut World, wrist: &mut Camera, label: &str) -> Result<()> {
        self.frames.push((label.to_string(), self.third.render(&mut world.data)?, wrist.render(&mut world.data)?));
        Ok(())
    }
}

impl EpisodeObserver for Recorder<'_> {
    fn begin(&mut self, world: &mut World) -> Result<()> {
        world.start_recording(every(world));
        self.phases.push(Phase { from: 0, colour: APPROACH });
        Ok(())
    }

    fn moment(&mut self, world: &mut World, wrist: &mut Camera, label: &str) -> Result<()> {
        self.snap(world, wrist, label)
    }

    fn phase(&mut self, world: &World, phase: EpisodePhase) {
        let colour = match phase {
            EpisodePhase::Approach => APPROACH,
            EpisodePhase::Correction => CORRECTION,
            EpisodePhase::Replay => REPLAY,
        };
        if phase != EpisodePhase::Approach {
            self.phases.push(Phase { from: world.recorded(), colour });
        }
    }

    fn end(&mut self, world: &mut World, wrist: &mut Camera, success: bool) -> Result<()> {
        let recording = world.stop_recording();
        self.snap(world, wrist, if success { "success" } else { "failure" })?;
        save_strip(&self.stem.with_extension("png"), &self.frames)?;
        write_gif(&self.stem.with_extension("gif"), world.model(), self.third, wrist, &recording.states, &self.phases)?;
        Ok(())
    }
}

/// A PNG strip: one column per key moment, the third-person view above the wrist view.
fn save_strip(path: &Path, frames: &[(String, Image, Image)]) -> Result<()> {
    let Some((_, first_third, first_wrist)) = frames.first() else { return Ok(()) };
    let (w, h) = (first_third.width, first_third.height);
    let scale = (h / first_wrist.height).max(1);
    let wh = first_wrist.height * scale;
    let width = w * frames.len();
    let mut strip = Image { width, height: h + wh, rgb: vec![0; width * (h + wh) * 3] };
    let mut put = |x: usize, y: usize, px: &[u8]| {
        let k = (y * width + x) * 3;
        strip.rgb[k..k + 3].copy_from_slice(&px[..3]);
    };
    for (i, (_, third, wrist)) in frames.iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                let k = (y * w + x) * 3;
                put(i * w + x, y, &third.rgb[k..]);
            }
        }
        let ww = wrist.width;
        let off = w.saturating_sub(ww * scale) / 2;
        for y in 0..wh {
            for x in 0..(ww * scale).min(w) {
                let k = ((y / scale) * ww + x / scale) * 3;
                put(i * w + off + x, h + y, &wrist.rgb[k..]);
            }
        }
    }
    strip.save_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40×30 frame: grey, a red square at `x`, a blue stripe that never moves.
    fn frame(x: usize) -> Vec<u8> {
        let (w, h) = (40, 30);
        let mut f = vec![128u8; w * h * 3];
        for y in 0..h {
            for c in 0..w {
                let px = if (x..x + 6).contains(&c) && (10..16).contains(&y) {
                    [220, 30, 30]
                } else if y >= 26 {
                    [30, 30, 220]
                } else {
                    [128, 128, 128]
                };
                f[(y * w + c) * 3..][..3].copy_from_slice(&px);
            }
        }
        f
    }

    /// Composites the decoded GIF frame by frame; returns each frame's (mean, worst) error
    /// against `frames` and whether every later frame was cropped.
    fn decode_errors(frames: &[Vec<u8>]) -> (Vec<(f64, u8)>, bool) {
        let bytes = encode_gif(40, 30, frames.len(), |i| Ok(frames[i].clone())).unwrap();
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::Indexed);
        let mut d = opts.read_info(&bytes[..]).unwrap();
        let palette = d.global_palette().unwrap().to_vec();
        let mut canvas = vec![0u8; 40 * 30 * 3];
        let (mut errs, mut cropped) = (Vec::new(), true);
        while let Some(f) = d.read_next_frame().unwrap() {
            for y in 0..f.height as usize {
                for x in 0..f.width as usize {
                    let i = f.buffer[y * f.width as usize + x];
                    if Some(i) != f.transparent {
                        let k = ((f.top as usize + y) * 40 + f.left as usize + x) * 3;
                        canvas[k..k + 3].copy_from_slice(&palette[i as usize * 3..][..3]);
                    }
                }
            }
            let n = errs.len();
            let d: Vec<u8> = canvas.iter().zip(&frames[n]).map(|(a, b)| a.abs_diff(*b)).collect();
            errs.push((d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64, *d.iter().max().unwrap()));
            cropped &= n == 0 || f.width < 40 || f.height < 30;
        }
        (errs, cropped)
    }

    #[test]
    fn the_gif_composites_back_to_every_frame() {
        // Few colours: the palette is exact, so is every composited frame.
        let frames: Vec<Vec<u8>> = (0..12).map(|i| frame(2 * i)).chain([frame(22), frame(22)]).collect();
        let (errs, cropped) = decode_errors(&frames);
        assert_eq!(errs.len(), frames.len());
        assert!(errs.iter().all(|&(_, worst)| worst == 0), "{errs:?}");
        assert!(cropped, "a later frame is not cropped to what changed");
        // Thousands of colours (a gradient under the square): a learnt palette, as close on the
        // last frame as on the first (differencing adds no error of its own).
        let graded: Vec<Vec<u8>> = frames
            .iter()
            .map(|f| {
                let mut g = f.clone();
                for (k, px) in g.chunks_exact_mut(3).enumerate() {
                    if px[0] == 128 {
                        px.copy_from_slice(&[(k % 40 * 6) as u8, (k / 40 * 8) as u8, 100]);
                    }
                }
                g
            })
            .collect();
        // A colour only in a frame the palette's sample skipped (frame 1 of 14: every second
        // frame is sampled) is drawn in the nearest colour the sample had.
        let mut odd = frames.clone();
        odd[1][..3].copy_from_slice(&[200, 40, 40]);
        let (errs, _) = decode_errors(&odd);
        assert_eq!(errs[1].1, 20, "{errs:?}");
        let (errs, _) = decode_errors(&graded);
        assert_eq!(errs.len(), graded.len());
        assert!(errs[0].0 < 8.0 && errs.iter().all(|&(mean, _)| mean <= errs[0].0 + 0.5), "{errs:?}");
    }
}
