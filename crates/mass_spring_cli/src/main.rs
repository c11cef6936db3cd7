//! # mass-spring
//!
//! Runs, checks and records scene files (`docs/scene-format.md`) headless, as fast as the machine
//! goes — through the plugin, in a Bevy `App` of its own, so that every number it prints is what
//! a game running the same file gets.
//!
//! ```text
//! mass-spring run SCENE [--steps N | --seconds T] [--sample-rate HZ] [--integrator NAME]
//!                       [--substeps N] [--threads N] [--record-every K] [--out FILE.csv]
//!                       [--summary] [--checkpoint PATH [--checkpoint-every N]] [--resume PATH]
//!                       [--wav OUT.wav --listen NAME[:x|y|z][:velocity] ... [--wav-gain G]
//!                        [--wav-float]]
//! mass-spring check SCENE [--json]
//! mass-spring report SCENE [--seconds T] [--json] [--threads N]
//! mass-spring tune SCENE --tolerance E [--seconds T] [--metric position|energy|frequency]
//!                        [--chart PNG] [--write] [--json] [--repeats N] [--threads N]
//! ```
//!
//! Exit status: 0 success; 1 `check` found the model unstable, or `tune` found nothing within
//! the tolerance; 2 bad input (a malformed scene,
//! a wrong option, a checkpoint that is corrupt or of another run), with one message naming the
//! file and where. No partial output file is left, except the one a checkpoint can resume.

mod checkpoint;
mod report;
mod run;
mod tune;
mod wav;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use bevy_mass_spring_physics::snapshot::fnv1a;
use bevy_mass_spring_physics::{ModelError, PhysicsVector};
use clap::{Args, Parser, Subcommand};
use glam::{Vec2, Vec3};
use mass_spring_core::StabilityReport;
use mass_spring_scene::{HeadlessScene, SceneFile};
use serde_json::json;

/// Runs and checks mass-spring scene files headless, through the bevy_mass_spring plugin.
#[derive(Parser)]
#[command(name = "mass-spring", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
// Parsed once per process: the size of the `run` variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum Command {
    /// Simulates a scene; writes its states as CSV and a JSON summary.
    Run(RunArgs),
    /// Predicts whether a scene is stable under its integrator and sample rate (exit 1 if not).
    Check(CheckArgs),
    /// Runs a scene and reports what it does not need: a lower dimension, links and
    /// macro-links that never acted, masses that never moved, negligible links.
    Report(ReportArgs),
    /// Finds the cheapest integrator, sample rate and substeps that run a scene within an
    /// accuracy, against a converged reference (exit 1 if nothing meets it).
    Tune(TuneArgs),
}

#[derive(Args)]
struct RunArgs {
    /// The scene file (RON, see docs/scene-format.md).
    scene: PathBuf,
    /// Clock steps to run [default: one second of simulated time].
    #[arg(long, value_name = "N", conflicts_with = "seconds")]
    steps: Option<u64>,
    /// Simulated seconds to run (rounded to whole clock steps).
    #[arg(long, value_name = "T")]
    seconds: Option<f64>,
    /// The sample rate Fe in Hz, instead of the scene's.
    #[arg(long, value_name = "HZ")]
    sample_rate: Option<f32>,
    /// The integrator, instead of the scene's: leapfrog, symplectic-euler, explicit-euler,
    /// velocity-verlet, rk4, implicit-euler.
    #[arg(long, value_name = "NAME")]
    integrator: Option<String>,
    /// Steps of h/N per clock step, instead of the scene's (rows and events count clock steps).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    substeps: Option<u32>,
    /// Worker threads of the solver (the results are the same bits for any count).
    #[arg(long, value_name = "N", default_value_t = 1)]
    threads: usize,
    /// Lets settled parts sleep (calm below 1 cm/s for 0.5 s): faster, and no longer the
    /// integrator's exact run (off by default). A sleeping mass's rows hold it where it sleeps.
    #[arg(long, conflicts_with_all = ["resume", "checkpoint"])]
    sleep: bool,
    /// Writes a CSV row per mass every K clock steps (and at step 0).
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    record_every: u64,
    /// The CSV file (step,time,name,x,y,z,vx,vy,vz); written whole or not at all.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Prints a JSON summary on stdout: steps, masses, links, step_seconds, links_broken,
    /// diverged, divergence (step, cause, growth, fix: stiffness, damping and sample_rate
    /// factors, each alone making the model stable), energy_start, energy_end.
    #[arg(long)]
    summary: bool,
    /// Writes a checkpoint of the whole run to PATH (atomically: a kill at any instant leaves
    /// the previous one whole); the CSV is then kept as FILE.csv.partial until the run ends.
    #[arg(long, value_name = "PATH")]
    checkpoint: Option<PathBuf>,
    /// Clock steps between checkpoints [default: one simulated second].
    #[arg(long, value_name = "N", requires = "checkpoint", value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: Option<u64>,
    /// Continues the run a checkpoint saved: given the same arguments plus --resume, the CSV and
    /// the summary are those of the run that was never interrupted.
    #[arg(long, value_name = "PATH")]
    resume: Option<PathBuf>,
    /// Renders the listened masses to a WAV file at the world's sample rate, one sample a
    /// clock step (16-bit PCM, normalised to a peak of 1 unless --wav-gain).
    #[arg(long, value_name = "OUT.wav", requires = "listen", conflicts_with_all = ["resume", "checkpoint"])]
    wav: Option<PathBuf>,
    /// A mass to listen to, NAME[:x|y|z][:velocity]: its displacement from where it started
    /// along the axis (x by default), or its velocity. Repeat to sum several.
    #[arg(long, value_name = "NAME[:x|y|z][:velocity]", requires = "wav")]
    listen: Vec<String>,
    /// A fixed gain instead of normalising (clipped samples are counted and warned of).
    #[arg(long, value_name = "G", requires = "wav")]
    wav_gain: Option<f32>,
    /// Writes 32-bit float samples instead of 16-bit PCM.
    #[arg(long, requires = "wav")]
    wav_float: bool,
}

#[derive(Args)]
struct CheckArgs {
    /// The scene file.
    scene: PathBuf,
    /// Prints the verdict as JSON: stable, highest_mode_ka, highest_mode_za, limit, margin,
    /// advice.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ReportArgs {
    /// The scene file.
    scene: PathBuf,
    /// Simulated seconds to run.
    #[arg(long, value_name = "T", default_value_t = 1.0)]
    seconds: f64,
    /// Prints one JSON object: steps, seconds, masses, links, diverged, findings.
    #[arg(long)]
    json: bool,
    /// Worker threads of the solver.
    #[arg(long, value_name = "N", default_value_t = 1)]
    threads: usize,
}

#[derive(Args)]
struct TuneArgs {
    /// The scene file.
    scene: PathBuf,
    /// The error not to exceed, in the metric's unit (m, J, or relative for frequency).
    #[arg(long, value_name = "E")]
    tolerance: f64,
    /// Simulated seconds of every run.
    #[arg(long, value_name = "T", default_value_t = 1.0)]
    seconds: f64,
    /// What the error measures: the largest distance of any mass from its reference position
    /// at any step (m), the largest energy difference (J), or the relative error of the
    /// frequency of the coordinate that moves most.
    #[arg(long, value_enum, default_value_t = tune::Metric::Position)]
    metric: tune::Metric,
    /// Draws the scene's work-precision diagram (error against cost) to PNG, its CSV beside.
    #[arg(long, value_name = "PNG")]
    chart: Option<PathBuf>,
    /// Writes the choice into the scene file (comments and layout kept; ka and za rescaled to
    /// the new rate), or refuses and leaves it as it is.
    #[arg(long)]
    write: bool,
    /// Prints one JSON object: reference, table, choice.
    #[arg(long)]
    json: bool,
    /// Timed runs of each configuration; its cost is their median.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    repeats: u32,
    /// Worker threads of the solver.
    #[arg(long, value_name = "N", default_value_t = 1)]
    threads: usize,
}

fn load(path: &Path) -> Result<SceneFile, String> {
    load_hashed(path).map(|(file, _)| file)
}

/// The scene file and a hash of its bytes (what a checkpoint is tied to).
fn load_hashed(path: &Path) -> Result<(SceneFile, u64), String> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: cannot read: {e}"))?;
    let file = mass_spring_scene::parse(&text, &name).map_err(|e| e.to_string())?;
    Ok((file, fnv1a(text.as_bytes())))
}

/// The scene spawned headless.
fn start<V: PhysicsVector>(
    file: &SceneFile,
    name: &str,
    threads: usize,
) -> Result<HeadlessScene<V>, String> {
    HeadlessScene::<V>::new(file, name, threads).map_err(|e| e.to_string())
}

/// The first model error as one message naming the file and the entity's name, if any.
fn refused<V: PhysicsVector>(scene: &mut HeadlessScene<V>, name: &str) -> Result<(), String> {
    match scene.drain::<ModelError>().first() {
        None => Ok(()),
        Some(error) => {
            let spawned = scene.spawned();
            let what = spawned
                .masses
                .iter()
                .position(|&e| e == error.entity)
                .map(|i| format!("mass \"{}\"", spawned.names[i]))
                .or_else(|| {
                    let l = spawned.links.iter().position(|&e| e == error.entity)?;
                    Some(format!("link #{l}"))
                })
                .or_else(|| {
                    let o = spawned.obstacles.iter().position(|&e| e == error.entity)?;
                    Some(format!("obstacle #{o}"))
                })
                .unwrap_or_else(|| format!("{}", error.entity));
            Err(format!("{name}: {what}: {error}"))
        }
    }
}

/// The scene file with the command line's overrides.
fn overridden(mut file: SceneFile, run: &RunArgs) -> SceneFile {
    if let Some(fe) = run.sample_rate {
        file.sample_rate = fe;
    }
    if let Some(i) = &run.integrator {
        file.integrator = i.clone();
    }
    if let Some(n) = run.substeps {
        file.substeps = n;
    }
    file
}

fn cmd_run(run: RunArgs) -> Result<(), String> {
    let name = run.scene.display().to_string();
    let (file, hash) = load_hashed(&run.scene)?;
    let file = overridden(file, &run);
    let result = match file.dimension {
        1 => run::run_scene::<f32>(&run, &file, &name, hash),
        2 => run::run_scene::<Vec2>(&run, &file, &name, hash),
        3 => run::run_scene::<Vec3>(&run, &file, &name, hash),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    };
    // A failed run leaves no partial CSV — unless a checkpoint can resume it.
    let resumable = run.checkpoint.is_some() || run.resume.is_some();
    if result.is_err()
        && !resumable
        && let Some(out) = &run.out
    {
        let _ = std::fs::remove_file(run::partial_of(out));
    }
    result
}

/// The plugin's stability verdict on the scene as its solver compiled it.
fn check<V: PhysicsVector>(file: &SceneFile, name: &str) -> Result<StabilityReport, String> {
    let mut scene = start::<V>(file, name, 1)?;
    refused(&mut scene, name)?;
    scene
        .solver()
        .stability()
        .cloned()
        .ok_or_else(|| format!("{name}: the solver gave no verdict"))
}

fn cmd_check(args: CheckArgs) -> Result<bool, String> {
    let name = args.scene.display().to_string();
    let file = load(&args.scene)?;
    let report = match file.dimension {
        1 => check::<f32>(&file, &name),
        2 => check::<Vec2>(&file, &name),
        3 => check::<Vec3>(&file, &name),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    }?;
    if args.json {
        println!(
            "{}",
            json!({
                "stable": report.stable,
                "highest_mode_ka": report.highest_mode_ka,
                "highest_mode_za": report.highest_mode_za,
                "limit": if report.limit.is_finite() { json!(report.limit) } else { json!(null) },
                "margin": report.margin,
                "advice": report.advice,
            })
        );
    } else {
        println!("{name}: {}", report.advice);
    }
    Ok(report.stable)
}

/// The scene's mass names, in file order (validates it too).
fn names<V: PhysicsVector>(
    file: &SceneFile,
    name: &str,
    threads: usize,
) -> Result<Vec<String>, String> {
    let mut scene = start::<V>(file, name, threads)?;
    refused(&mut scene, name)?;
    Ok(scene.spawned().names.clone())
}

fn tune_scene<V: PhysicsVector>(
    args: &TuneArgs,
    file: &SceneFile,
    name: &str,
) -> Result<tune::Tuning, String> {
    let request = tune::Request {
        tolerance: args.tolerance,
        seconds: args.seconds,
        metric: args.metric,
        repeats: args.repeats,
        threads: args.threads,
    };
    let names = names::<V>(file, name, args.threads)?;
    tune::tune::<V>(file, &names, name, &request)
}

fn cmd_tune(args: TuneArgs) -> Result<bool, String> {
    let name = args.scene.display().to_string();
    if !(args.tolerance.is_finite() && args.tolerance > 0.0) {
        return Err(format!(
            "--tolerance {}: must be a number > 0",
            args.tolerance
        ));
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(format!("--seconds {}: must be a number > 0", args.seconds));
    }
    let text =
        std::fs::read_to_string(&args.scene).map_err(|e| format!("{name}: cannot read: {e}"))?;
    let file = mass_spring_scene::parse(&text, &name).map_err(|e| e.to_string())?;
    let tuning = match file.dimension {
        1 => tune_scene::<f32>(&args, &file, &name),
        2 => tune_scene::<Vec2>(&args, &file, &name),
        3 => tune_scene::<Vec3>(&args, &file, &name),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    }?;
    if args.json {
        println!("{}", tuning.to_json());
    } else {
        print!("{}", tuning.to_text(&name));
    }
    if let Some(png) = &args.chart {
        tune::chart(png, &tuning, &name)?;
        eprintln!("wrote {} and its CSV", png.display());
    }
    if args.write {
        let Some(row) = tuning.chosen() else {
            eprintln!("{name}: --write: no configuration to write; the file is unchanged");
            return Ok(false);
        };
        let said = tune::write_choice(
            &args.scene,
            &text,
            &file,
            row.sample_rate,
            row.integrator,
            row.rung.substeps,
        )?;
        eprintln!("{said}");
    }
    Ok(tuning.choice.is_some())
}

fn cmd_report(args: ReportArgs) -> Result<(), String> {
    let name = args.scene.display().to_string();
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(format!("--seconds {}: must be a number > 0", args.seconds));
    }
    let file = load(&args.scene)?;
    let (seconds, threads) = (args.seconds, args.threads);
    let report = match file.dimension {
        1 => report::report_scene::<f32>(&file, &name, seconds, threads),
        2 => report::report_scene::<Vec2>(&file, &name, seconds, threads),
        3 => report::report_scene::<Vec3>(&file, &name, seconds, threads),
        d => Err(format!("{name}: dimension {d} (must be 1, 2 or 3)")),
    }?;
    if args.json {
        println!("{report}");
    } else {
        print!("{}", report::to_text(&name, &report));
    }
    Ok(())
}

fn success_or_1(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    // Usage errors: clap's message (with a suggestion for a misspelt flag), exit 2.
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(run) => cmd_run(run).map(|()| ExitCode::SUCCESS),
        // Exit 1: `check` found the model unstable, `tune` nothing within the tolerance.
        Command::Check(args) => cmd_check(args).map(success_or_1),
        Command::Report(args) => cmd_report(args).map(|()| ExitCode::SUCCESS),
        Command::Tune(args) => cmd_tune(args).map(success_or_1),
    };
    result.unwrap_or_else(|message| {
        eprintln!("mass-spring: {message}");
        ExitCode::from(2)
    })
}
