//! `--screenshot PATH [--frames N]`: run N frames (default 120), save the window as a PNG, exit.
//! Every windowed example accepts it, so that a script can look at them under Xvfb.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured, save_to_disk};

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
                    frames = n
                        .parse()
                        .map_err(|_| format!("--frames: '{n}' is not a frame count"))?;
                }
                _ => {}
            }
        }
        Ok(path.map(|path| ScreenshotRequest {
            path,
            frames,
            elapsed: 0,
            captured: false,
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
                app.insert_resource(request).add_systems(Last, capture);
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

fn capture(
    mut commands: Commands,
    mut request: ResMut<ScreenshotRequest>,
    mut exit: MessageWriter<AppExit>,
) {
    request.elapsed += 1;
    if request.captured {
        exit.write(AppExit::Success);
    } else if request.elapsed == request.frames {
        commands
            .spawn(Screenshot::primary_window())
            .observe(save_to_disk(request.path.clone()))
            .observe(
                |_: On<ScreenshotCaptured>, mut request: ResMut<ScreenshotRequest>| {
                    request.captured = true;
                },
            );
    } else if request.elapsed > request.frames + CAPTURE_TIMEOUT_FRAMES {
        error!("no screenshot captured after {CAPTURE_TIMEOUT_FRAMES} frames");
        exit.write(AppExit::from_code(1));
    }
}
