//! `--screenshot PATH [--frames N]`: run N frames (default 120), save the window as a PNG, exit.
//! Every windowed example accepts it, so that a script can look at them under Xvfb.
//!
//! Each frame then advances time by exactly one fixed timestep (`1/64 s` by default, whatever
//! the machine's speed): frame N shows the same simulated instant on every machine.
//!
//! Before exiting 0 it checks what it saw: the image is not blank (its luminance varies, and
//! enough pixels differ from the background) and the model is in view (most PMats project inside
//! the window). Otherwise it says which check failed and exits 1.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured, save_to_disk};
use bevy_mass_spring_physics::PMat;

/// Frames to wait for the capture before giving up with an error.
const CAPTURE_TIMEOUT_FRAMES: u32 = 600;

/// A pending screenshot (a resource, present only when one was asked for).
#[derive(Resource, Clone, Debug)]
pub struct ScreenshotRequest {
    /// Where the PNG goes.
    pub path: PathBuf,
    /// Frames to run before capturing.
    pub frames: u32,
    elapsed: u32,
    captured: bool,
    /// What the image checks found, once captured: `Err` says what is wrong.
    verdict: Option<Result<ImageStats, String>>,
}

/// What the screenshot checks measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageStats {
    /// Standard deviation of the pixels' luminance (0–255).
    pub luma_std: f32,
    /// Fraction of pixels differing from the most common colour by more than 24 levels.
    pub foreground: f32,
}

/// A blank or uniform image has a luminance deviation below this.
pub const MIN_LUMA_STD: f32 = 2.0;
/// Fewer foreground pixels than this fraction: nothing was drawn.
pub const MIN_FOREGROUND: f32 = 0.002;
/// At least this fraction of the PMats must project inside the window.
pub const MIN_IN_VIEW: f32 = 0.5;

/// Luminance deviation and foreground fraction of 8-bit RGBA (or BGRA) pixels.
pub fn image_stats(pixels: &[u8]) -> ImageStats {
    let n = pixels.len() / 4;
    if n == 0 {
        return ImageStats {
            luma_std: 0.0,
            foreground: 0.0,
        };
    }
    let (mut sum, mut sum2) = (0f64, 0f64);
    let mut histogram = std::collections::HashMap::<[u8; 3], usize>::new();
    for px in pixels.chunks_exact(4) {
        let luma = (f64::from(px[0]) + f64::from(px[1]) + f64::from(px[2])) / 3.0;
        sum += luma;
        sum2 += luma * luma;
        *histogram.entry([px[0], px[1], px[2]]).or_default() += 1;
    }
    let mean = sum / n as f64;
    let std = (sum2 / n as f64 - mean * mean).max(0.0).sqrt();
    let background = histogram
        .iter()
        .max_by_key(|(_, count)| **count)
        .map(|(c, _)| *c)
        .unwrap_or_default();
    let foreground = pixels
        .chunks_exact(4)
        .filter(|px| (0..3).any(|k| px[k].abs_diff(background[k]) > 24))
        .count();
    ImageStats {
        luma_std: std as f32,
        foreground: foreground as f32 / n as f32,
    }
}

impl ImageStats {
    /// `Err` naming the check that fails.
    pub fn check(self) -> Result<Self, String> {
        if self.luma_std < MIN_LUMA_STD {
            Err(format!(
                "the image is blank: luminance deviation {:.2} < {MIN_LUMA_STD}",
                self.luma_std
            ))
        } else if self.foreground < MIN_FOREGROUND {
            Err(format!(
                "nothing drawn: {:.3} % of pixels differ from the background (< {} %)",
                100.0 * self.foreground,
                100.0 * MIN_FOREGROUND
            ))
        } else {
            Ok(self)
        }
    }
}

impl ScreenshotRequest {
    /// Parses `--screenshot PATH [--frames N]` from the command line. `Err` names what is wrong.
    pub fn from_args(args: impl IntoIterator<Item = String>) -> Result<Option<Self>, String> {
        let mut path = None;
        let mut frames = 120;
        let mut args = args.into_iter();
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--screenshot" => {
                    path = Some(PathBuf::from(
                        args.next().ok_or("--screenshot needs a file path")?,
                    ));
                }
                "--frames" => {
                    let n = args.next().ok_or("--frames needs a number")?;
                    frames = n.parse().ok().filter(|&f: &u32| f > 0).ok_or_else(|| {
                        format!("--frames: '{n}' is not a frame count (1 or more)")
                    })?;
                }
                _ => {}
            }
        }
        Ok(path.map(|path| ScreenshotRequest {
            path,
            frames,
            elapsed: 0,
            captured: false,
            verdict: None,
        }))
    }
}

/// Takes the screenshot asked for on the command line, if any, then exits.
#[derive(Default)]
pub struct ScreenshotPlugin;

impl Plugin for ScreenshotPlugin {
    fn build(&self, app: &mut App) {
        match ScreenshotRequest::from_args(std::env::args().skip(1)) {
            Ok(Some(request)) => {
                app.insert_resource(request)
                    .insert_resource(bevy::time::TimeUpdateStrategy::FixedTimesteps(1))
                    .add_systems(Last, capture);
            }
            Ok(None) => {}
            Err(message) => {
                error!("{message}");
                app.add_systems(Startup, |mut exit: MessageWriter<AppExit>| {
                    exit.write(AppExit::from_code(2));
                });
            }
        }
    }
}

/// Points a scene without PMats wants in view for the screenshot check (a world drawn by the
/// game itself, an audio world's string): checked as if they were PMats.
#[derive(Resource, Clone, Debug, Default)]
pub struct ScreenshotFocus(pub Vec<Vec3>);

/// Positions of every PMat of any dimension.
#[derive(bevy::ecs::system::SystemParam)]
struct AllPMats<'w, 's> {
    d1: Query<'w, 's, &'static PMat<f32>>,
    d2: Query<'w, 's, &'static PMat<Vec2>>,
    d3: Query<'w, 's, &'static PMat<Vec3>>,
    focus: Option<Res<'w, ScreenshotFocus>>,
}

impl AllPMats<'_, '_> {
    fn positions(&self) -> Vec<Vec3> {
        use mass_spring_core::Vector;
        let d1 = self.d1.iter().map(|p| p.position.to_vec3());
        let d2 = self.d2.iter().map(|p| p.position.to_vec3());
        let d3 = self.d3.iter().map(|p| p.position);
        let focus = self.focus.iter().flat_map(|f| f.0.iter().copied());
        d1.chain(d2).chain(d3).chain(focus).collect()
    }
}

/// Fraction of `positions` inside the viewport of the active camera with the highest order.
fn fraction_in_view(cameras: &Query<(&Camera, &GlobalTransform)>, positions: &[Vec3]) -> f32 {
    let Some((camera, transform)) = cameras
        .iter()
        .filter(|(c, _)| c.is_active)
        .max_by_key(|(c, _)| c.order)
    else {
        return 0.0;
    };
    let Some(size) = camera.logical_viewport_size() else {
        return 0.0;
    };
    let inside = positions
        .iter()
        .filter_map(|&p| camera.world_to_viewport(transform, p).ok())
        .filter(|s| s.x >= 0.0 && s.y >= 0.0 && s.x <= size.x && s.y <= size.y)
        .count();
    inside as f32 / positions.len().max(1) as f32
}

fn capture(
    mut commands: Commands,
    mut request: ResMut<ScreenshotRequest>,
    mut exit: MessageWriter<AppExit>,
    pmats: AllPMats,
    cameras: Query<(&Camera, &GlobalTransform)>,
) {
    request.elapsed += 1;
    if request.captured {
        let code = match request.verdict.clone() {
            Some(Ok(stats)) => {
                info!(
                    "screenshot {}: luminance deviation {:.1}, {:.1} % foreground",
                    request.path.display(),
                    stats.luma_std,
                    100.0 * stats.foreground
                );
                AppExit::Success
            }
            Some(Err(message)) => {
                error!("screenshot {}: {message}", request.path.display());
                AppExit::from_code(1)
            }
            None => AppExit::from_code(1),
        };
        exit.write(code);
    } else if request.elapsed == request.frames {
        let positions = pmats.positions();
        let in_view = fraction_in_view(&cameras, &positions);
        // Saved either way, so that a failure can be looked at.
        let view = if positions.is_empty() {
            Err(
                "the model is not in view: no PMat (or ScreenshotFocus point) exists yet"
                    .to_string(),
            )
        } else if in_view < MIN_IN_VIEW {
            Err(format!(
                "the model is not in view: {:.0} % of {} PMats inside the window (< {:.0} %)",
                100.0 * in_view,
                positions.len(),
                100.0 * MIN_IN_VIEW
            ))
        } else {
            Ok(())
        };
        commands
            .spawn(Screenshot::primary_window())
            .observe(save_to_disk(request.path.clone()))
            .observe(
                move |captured: On<ScreenshotCaptured>, mut request: ResMut<ScreenshotRequest>| {
                    let stats = captured
                        .image
                        .data
                        .as_deref()
                        .map(image_stats)
                        .ok_or_else(|| "the captured image has no pixels".to_string());
                    let verdict = view.clone().and(stats).and_then(ImageStats::check);
                    request.verdict = Some(verdict);
                    request.captured = true;
                },
            );
    } else if request.elapsed > request.frames + CAPTURE_TIMEOUT_FRAMES {
        error!("no screenshot captured after {CAPTURE_TIMEOUT_FRAMES} frames");
        exit.write(AppExit::from_code(1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blank_and_drawn_images() {
        let mut pixels = vec![30u8; 100 * 100 * 4];
        assert!(image_stats(&pixels).check().is_err());
        // A 10 × 10 white square: 1 % foreground; luminance deviation sqrt(p(1−p))·225.
        for y in 0..10 {
            for x in 0..10 {
                let i = 4 * (y * 100 + x);
                pixels[i..i + 3].fill(255);
            }
        }
        let stats = image_stats(&pixels);
        assert!((stats.foreground - 0.01).abs() < 1e-6);
        let expected = (0.01f32 * 0.99).sqrt() * 225.0;
        assert!((stats.luma_std - expected).abs() < 0.01, "{stats:?}");
        assert!(stats.check().is_ok());
        // One pixel is not a drawing.
        let mut pixels = vec![30u8; 100 * 100 * 4];
        pixels[0..3].fill(255);
        assert!(image_stats(&pixels).check().is_err());
    }

    #[test]
    fn arguments() {
        let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
        let r = ScreenshotRequest::from_args(args("--screenshot a.png --frames 30")).unwrap();
        assert_eq!(r.as_ref().map(|r| r.frames), Some(30));
        assert!(
            ScreenshotRequest::from_args(args("--dim 3"))
                .unwrap()
                .is_none()
        );
        let err = ScreenshotRequest::from_args(args("--screenshot a.png --frames x")).unwrap_err();
        assert!(err.contains("'x'"), "{err}");
        assert!(ScreenshotRequest::from_args(args("--screenshot a.png --frames 0")).is_err());
        assert!(ScreenshotRequest::from_args(args("--screenshot")).is_err());
    }
}
